// libFuzzer target for the master's frame handling (vdc::master::MasterNode::handle) in a running
// control cycle. Each input starts a two-module arm of tests/master's VirtualArm (real
// ModuleNodes, a rigid-body plant, virtual time) to running, then the records the rest of the
// input is split into put frames on the bus to the master: raw bytes (as received, or with the
// CRC made right) from a module's MAC or another station, or replies of the module encoders
// (A, C, STATUS_REPORT, DISCOVERY_REPLY) with fuzzed values for the current cycle or any; and
// cycles run in between. Checked on every frame the master sends and after every step:
//   - every D it sends decodes, is finite, within the wire's torque scale, and in the ctc/pid
//     baselines (D = joint torque) within the module's limits.torque;
//   - every frame it sends is a well-formed message;
//   - its state machine is consistent: once running it never goes back to a start-up phase,
//     done and failed are final, a cycling master has its runtime, cycle counters only grow.
// The first byte picks the setup: bit 0 full32, bits 1-2 the controller (vdc, ctc, pid),
// bit 3 --on-loss stop, bit 4 the bus key.
//
// Speed: a start-up (discovery, descriptors, CONFIGURE, ENABLE) costs far more than a short
// input's cycles, and neither MasterNode (it owns its runtime) nor the arm can be copied. So one
// start-up serves many inputs: each setup keeps a long-running session and every input is
// appended to it as more records of its run, the module faults cleared first (replies delivered
// as normal). A session starts anew only when its master leaves the running states (running,
// held, resuming: at its planned end, stopping, done, or failed) or after kSessionInputs inputs.
// The run lasts the shipped 10 s (10^4 cycles, some hundreds of inputs), so sessions still reach
// their planned end. The checks hold across the whole session (a cycle count may not go down
// from one input to the next either), so none is weaker. The trade-off: an input no longer
// replays alone when what it broke depended on the inputs before it in its session.
// VDCBUS_FUZZ_FRESH=1 in the environment starts a fresh arm for every input (the slow way, each
// input alone): replay a crash file with it; if that passes, the failure needed its session, and
// the failing check writes the session's inputs to session-crash-<pid>/, and running the target
// on that directory's files (in order, one process, -detect_leaks=0 so that none runs twice)
// plays the session again, not yet exactly (tests/fuzz/findings/master_pid_torque_beyond_limit).
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <string>
#include <memory>
#include <span>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

#include "virtual_arm.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;
using namespace vdc::master;
namespace p = vdc::proto;

namespace {

// A session's inputs, in order (the first one started it), back to back: storage reserved when
// the session starts, so that recording an input allocates nothing (libFuzzer runs an input
// again under LeakSanitizer whenever it leaves more allocations than it found).
struct SessionInputs {
    std::vector<std::uint8_t> bytes;
    std::vector<std::size_t> ends;
    std::size_t size() const { return ends.size(); }
    bool empty() const { return ends.empty(); }
    std::span<const std::uint8_t> operator[](std::size_t i) const {
        const std::size_t begin = i == 0 ? 0 : ends[i - 1];
        return std::span<const std::uint8_t>(bytes).subspan(begin, ends[i] - begin);
    }
    void add(const std::uint8_t* data, std::size_t size) {
        bytes.insert(bytes.end(), data, data + size);
        ends.push_back(bytes.size());
    }
};
SessionInputs* session_inputs = nullptr;

// A failure can need the inputs before it: they are written to session-crash-<pid>/, numbered,
// so that `vdc_fuzz_master_frames session-crash-<pid>/*` runs them again in order.
void save_session() {
    if (session_inputs == nullptr || session_inputs->empty()) return;
    const std::string dir = "session-crash-" + std::to_string(::getpid());
    if (::mkdir(dir.c_str(), 0755) != 0) return;
    for (std::size_t i = 0; i < session_inputs->size(); ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "/%06zu", i);
        if (std::FILE* f = std::fopen((dir + name).c_str(), "wb")) {
            const std::span<const std::uint8_t> in = (*session_inputs)[i];
            std::fwrite(in.data(), 1, in.size(), f);
            std::fclose(f);
        }
    }
    std::fprintf(stderr, "vdc_fuzz_master_frames: the session's %zu inputs are in %s/\n", session_inputs->size(),
                 dir.c_str());
}

void check(bool ok) {
    if (ok) return;
    save_session();
    __builtin_trap();
}

struct Input {
    const std::uint8_t* d;
    std::size_t n, at = 0;
    bool more() const { return at < n; }
    std::uint8_t u8() { return at < n ? d[at++] : 0; }
    std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
    std::uint32_t u32() { return u16() | (std::uint32_t(u16()) << 16); }
    double f64() {
        std::uint64_t b = 0;
        for (int i = 0; i < 8; ++i) b |= std::uint64_t(u8()) << (8 * i);
        double x;
        std::memcpy(&x, &b, sizeof x);
        return x;
    }
    double value() {
        const std::uint8_t sel = u8();
        switch (sel % 16) {
            case 0: return f64();
            case 1: return std::numeric_limits<double>::quiet_NaN();
            case 2: return (sel & 0x10) ? HUGE_VAL : -HUGE_VAL;
            case 3: return (sel & 0x10) ? 1e300 : -1e300;
            default: return static_cast<std::int16_t>(u16()) / 3276.8;  // within ±10
        }
    }
};

const RobotDescription& robot() {
    static const RobotDescription r = [] {
        RobotDescription x = load_robot_file(VDCBUS_SOURCE_DIR "/robots/demo6.yaml");
        x.modules.resize(2);
        return x;
    }();
    return r;
}

bool start_up_phase(MasterPhase ph) {
    return ph == MasterPhase::discovering || ph == MasterPhase::describing || ph == MasterPhase::configuring ||
           ph == MasterPhase::ready || ph == MasterPhase::enabling || ph == MasterPhase::failed;
}

class Harness {
public:
    explicit Harness(std::uint8_t setup) {
        const RobotDescription& r = robot();
        o_.robot = r;
        o_.duration_s = 10.0;  // the shipped default: a session ends (stopping, done) every ~10^4 cycles
        o_.profile = (setup & 1) ? p::Profile::full32 : p::Profile::compact16;
        const int c = (setup >> 1) & 3;
        o_.controller = c == 1 ? Controller::ctc : c == 2 ? Controller::pid : Controller::vdc;
        if (setup & 8) o_.on_loss = OnLoss::stop;
        o_.verbose = false;
        o_.console_statistics = false;
        if (setup & 16) {
            p::AuthKey k;
            k.id = 1;
            k.bytes.fill(0x42);
            o_.auth = k;
            o_.identity = drv::station_bytes(drv::Address{test::kMasterMac, 0});
            o_.session_nonce.fill(0x21);
        }
        cfg_.profile = o_.profile;
        const auto mode = o_.controller == Controller::vdc ? moduled::ControllerMode::vdc : moduled::ControllerMode::torque;
        arm_ = std::make_unique<test::VirtualArm>(r, o_, mode);
        arm_->on_master_frame = [this](const TxFrame& f) { sent(f); };
    }

    bool start() {
        const MasterPhase ph = arm_->start_up();
        observe();
        return ph == MasterPhase::running;
    }

    // Whether the session can take more inputs: its master in the control cycle or recovering.
    bool in_session() const {
        const MasterPhase ph = arm_->node->phase();
        return ph == MasterPhase::running || ph == MasterPhase::held || ph == MasterPhase::resuming;
    }
    // Each input's records begin with the modules' replies delivered as normal.
    void clear_faults() {
        for (test::ModuleFaults& f : arm_->faults) f = test::ModuleFaults{};
    }
    SessionInputs inputs;  // this session's

    void run(Input& in) {
        while (in.more() && !arm_->finished()) {
            const std::uint8_t h = in.u8();
            const std::size_t k = (h >> 3) & 1;
            const drv::MacAddress from = (h & 0x10) ? drv::MacAddress{0x02, 0, 0, 0, 0x0e, 0x0e} : test::module_mac(k);
            const std::int64_t delay = std::int64_t(in.u8()) * 4'000;  // up to ~1 ms after now
            const MasterRuntime& rt = arm_->node->runtime();
            const std::uint32_t cycle = (h & 0x20) ? in.u32() : rt.cycle;
            const p::MessageContext ctx{cycle, rt.session, static_cast<std::uint16_t>(in.u8()), {}};
            const std::uint8_t status = in.u8();
            switch (h & 7) {
                case 0:
                case 1: {  // raw bytes, as received or with the CRC made right
                    std::vector<std::uint8_t> f(in.u8() + ((h & 0x40) ? 256u : 0u));
                    for (auto& b : f) b = in.u8();
                    if ((h & 7) == 1 && f.size() >= 8) {
                        const std::uint32_t crc = p::crc32c(std::span<const std::uint8_t>(f).first(f.size() - 4));
                        for (int i = 0; i < 4; ++i) f[f.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
                    }
                    arm_->inject_to_master(f, from, delay);
                    break;
                }
                case 2: {  // an A reply with any position and velocity
                    CommA a;
                    a.joint_position = in.value();
                    a.joint_velocity = in.value();
                    a.has_joint_velocity = (status & 0x80) != 0;
                    inject(p::encode_a_reply(buf_, cfg_, ctx, static_cast<std::uint8_t>(k + 1), status, a), from, delay);
                    break;
                }
                case 3: {  // a C reply with any net force
                    CommC c;
                    for (int i = 0; i < 6; ++i) c.required_net_force[i] = in.value();
                    inject(p::encode_c_reply(buf_, cfg_, ctx, static_cast<std::uint8_t>(k + 1), status, c), from, delay);
                    break;
                }
                case 4: {  // a STATUS_REPORT with any reason, result, state and fault bits
                    p::StatusReport s;
                    s.state = static_cast<p::ModuleState>(in.u8() % 5);
                    s.reason = static_cast<p::ReportReason>(in.u8() % 5);
                    s.result = static_cast<p::ReportResult>(in.u8() % 4);
                    s.fault_bits = in.u32();
                    s.saturation_count = in.u16();
                    inject(p::encode_status_report(buf_, ctx, cfg_.profile, static_cast<std::uint8_t>(k + 1), s), from, delay);
                    break;
                }
                case 5: {  // a DISCOVERY_REPLY (a module offering itself) with any identity
                    p::DiscoveryReply d;
                    d.name = p::fixed_text<32>((status & 1) ? robot().modules[k].name.c_str() : "x");
                    d.serial = p::fixed_text<16>((status & 2) ? "SN1" : "SN-OTHER");
                    d.descriptor_length = in.u32() % 8192;
                    for (auto& b : d.descriptor_hash) b = in.u8();
                    d.state = static_cast<p::ModuleState>(in.u8() % 5);
                    inject(p::encode_discovery_reply(buf_, ctx, cfg_.profile, static_cast<std::uint8_t>(k + 1), d), from, delay);
                    break;
                }
                case 6: {  // a module's replies lost, late or twice for a while
                    test::ModuleFaults& f = arm_->faults[k];
                    f.silent = (status & 1) != 0;
                    f.duplicate = (status & 2) != 0;
                    f.extra_delay_ns = (status & 4) ? std::int64_t(in.u8()) * 10'000 : 0;
                    break;
                }
                case 7: {  // the operator's resume
                    arm_->request_resume();
                    break;
                }
            }
            arm_->run_cycles(1 + (status >> 5));
            observe();
        }
    }

private:
    void inject(const p::Encoded& e, const drv::MacAddress& from, std::int64_t delay) {
        if (e.ok()) arm_->inject_to_master(std::span<const std::uint8_t>(buf_.data(), e.length), from, delay);
    }

    // Every frame the master sends, before the modules see it.
    void sent(const TxFrame& f) {
        check(f.length > 0 && f.length <= f.bytes.size());
        const auto v = p::decode_message(f.message());
        check(v.ok() && v.value.length == f.length);
        if (o_.auth) check(v.value.header.tag_length >= p::kAuthTagBytes);
        if (v.value.header.type != p::MsgType::d || !arm_->node->has_runtime()) return;
        const MasterRuntime& rt = arm_->node->runtime();
        std::array<p::DPackage, kMaxModules> d{};
        const auto n = p::decode_d_all(v.value, rt.proto, d);
        check(n.ok());
        for (std::size_t i = 0; i < n.value && i < d.size(); ++i) {
            const double x = d[i].value.projection_torque;
            check(std::isfinite(x) && std::abs(x) <= rt.proto.scales.torque * (1 + 1e-6));
            const std::size_t k = d[i].address - 1u;
            check(k < robot().modules.size());
            if (o_.controller != Controller::vdc) check(std::abs(x) <= robot().modules[k].limits.torque * (1 + 1e-6));
        }
        // What the master computed, not only what the wire carried.
        for (std::size_t k = 0; k < rt.n; ++k) check(std::isfinite(rt.d[k].projection_torque) || o_.controller != Controller::vdc);
    }

    void observe() {
        const MasterNode& m = *arm_->node;
        const MasterPhase ph = m.phase();
        if (was_ == MasterPhase::done || was_ == MasterPhase::failed) check(ph == was_);
        if (ran_) check(!start_up_phase(ph));
        if (ph == MasterPhase::running) ran_ = true;
        if (m.cycling()) check(m.has_runtime());
        if (m.has_runtime()) {
            const MasterRuntime& rt = m.runtime();
            check(rt.cycles_run >= cycles_run_ && rt.n == robot().modules.size());
            cycles_run_ = rt.cycles_run;
        }
        was_ = ph;
    }

    MasterOptions o_;
    p::ProtocolConfig cfg_;
    std::unique_ptr<test::VirtualArm> arm_;
    std::array<std::uint8_t, 2048> buf_{};
    MasterPhase was_ = MasterPhase::discovering;
    bool ran_ = false;
    std::uint64_t cycles_run_ = 0;
};

}  // namespace

namespace {
bool fresh_per_input = false;
// Bounds a session's length (virtual time, the plant's drift, the master's event log).
constexpr std::size_t kSessionInputs = 1000;
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    (void)robot();
    const char* fresh = std::getenv("VDCBUS_FUZZ_FRESH");
    fresh_per_input = fresh != nullptr && std::strcmp(fresh, "1") == 0;
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1 || size > 4096) return 0;
    Input in{data, size};
    const std::uint8_t setup = in.u8() & 31;  // the five bits the harness reads
    static std::array<std::unique_ptr<Harness>, 32> sessions;
    std::unique_ptr<Harness>& h = sessions[setup];
    if (fresh_per_input || !h || !h->in_session() || h->inputs.size() >= kSessionInputs) {
        session_inputs = nullptr;
        h.reset();
        h = std::make_unique<Harness>(setup);
        h->inputs.bytes.reserve(kSessionInputs * 256);
        h->inputs.ends.reserve(kSessionInputs);
        check(h->start());  // the arm reaches the control cycle before anything is fuzzed
    }
    h->inputs.add(data, size);
    session_inputs = &h->inputs;
    h->clear_faults();
    h->run(in);
    return 0;
}
