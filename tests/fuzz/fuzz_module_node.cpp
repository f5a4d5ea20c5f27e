// libFuzzer target for vdc::moduled::ModuleNode::handle (vdc-moduled's I/O-free core). Each
// input starts from a node that the master's encoders brought up (discovery, CONFIGURE,
// ENABLE, one full A/B/D cycle), then feeds it the records the rest of the input is split into:
// raw bytes (as received, or with the CRC made right), or frames of the master's encoders with
// fuzzed fields and values (A for any cycle, B with any numbers, D with any double, state
// commands, CONFIGURE), with time moving forward in between. Checked after every call:
//   - no torque beyond the descriptor's limits.torque ever reaches the joint, none that is not
//     finite, and none unless the node is enabled and has enabled the joint;
//   - while not enabled the joint is disabled, braked and at zero torque;
//   - the replies fit the caller's buffers and are well-formed messages (tagged, with a key);
//   - every counter only grows, and `frames` by exactly one per handle();
// Frames arrive at the start of their record's time step, so a long step makes a late D, and
// some "time passes" records are the edge finding the queue empty (queue_drained).
//   - with a bus key (NodeOptions::auth): a frame without a valid tag of a key the master holds
//     changes nothing (state, session, address, faults, joint) and is not answered.
// The first byte picks the setup: bit 0 torque mode (ctc/pid baselines), bit 1 full32, bit 2
// the bus key.
//
// Speed: building the node and the bring-up cost more than most inputs, so each setup is
// brought up once and that state saved (the node copied: it holds only values and a reference
// to the joint, which stays the same object; the joint's and the harness's state copied with
// it). Every input starts from a fresh copy of the saved state, the same state a bring-up
// gives, so an input still replays alone.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fake_joint.hpp"
#include "vdcbus/module_daemon/descriptor_identity.hpp"
#include "vdcbus/module_daemon/module_node.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;
using namespace vdc::moduled;
namespace p = vdc::proto;

namespace {

void check(bool ok) {
    if (!ok) __builtin_trap();
}

// The harness's own checks need no coverage feedback (it would only steer the search into
// them), and tracing the counter comparisons after every call was a large share of the time.
#define VDC_NO_COVERAGE __attribute__((no_sanitize("coverage")))

// The project's test joint, with every command the node gives it recorded and judged against
// the node's state at that moment.
class RecordingJoint final : public drv::JointHardware {
public:
    test::FakeJoint j;
    const ModuleNode* node = nullptr;
    double limit = 0.0;
    int commands = 0;  // every command_torque call, accepted or not

    bool read(drv::JointReading& out) noexcept override { return j.read(out); }
    bool command_torque(double t) noexcept override {
        ++commands;
        check(std::isfinite(t) && std::abs(t) <= limit);
        if (t != 0.0) check(j.enabled && node != nullptr && node->state() == State::enabled);
        return j.command_torque(t);
    }
    bool enable() noexcept override { return j.enable(); }
    void disable() noexcept override { j.disable(); }
    void set_brake(bool engaged) noexcept override { j.set_brake(engaged); }
    drv::FaultBits faults() const noexcept override { return j.faults(); }
    void clear_faults() noexcept override { j.clear_faults(); }
    void set_cycle_period(std::int64_t ns) noexcept override { j.set_cycle_period(ns); }
    std::int64_t next_poll_ns() const noexcept override { return j.next_poll_ns(); }
};

// Reads the input front to back; past the end every byte is 0.
struct Input {
    const std::uint8_t* d;
    std::size_t n, at = 0;
    bool more() const { return at < n; }
    std::uint8_t u8() { return at < n ? d[at++] : 0; }
    std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
    double f64() {
        std::uint64_t b = 0;
        for (int i = 0; i < 8; ++i) b |= std::uint64_t(u8()) << (8 * i);
        double x;
        std::memcpy(&x, &b, sizeof x);
        return x;
    }
    // Mostly plausible values, sometimes the awkward ones.
    double value() {
        const std::uint8_t sel = u8();
        switch (sel % 16) {
            case 0: return f64();
            case 1: return std::numeric_limits<double>::quiet_NaN();
            case 2: return (sel & 0x10) ? HUGE_VAL : -HUGE_VAL;
            case 3: return (sel & 0x10) ? 1e300 : -1e300;
            default: return static_cast<std::int16_t>(u16()) / 327.68;  // within ±100
        }
    }
};

const std::array<std::uint8_t, 6> kMasterMac{0x02, 0, 0, 0, 0, 0xfe};
const std::array<std::uint8_t, 6> kModuleMac{0x02, 0, 0, 0, 1, 1};

struct Fixture {
    RobotDescription robot;
    ModuleDescriptor desc;
    std::string text;
};
const Fixture& fixture() {
    static const Fixture f = [] {
        Fixture x;
        x.robot = load_robot_file(VDCBUS_SOURCE_DIR "/robots/demo6.yaml");
        x.desc = x.robot.modules[1];
        x.text = descriptor_text(x.desc);
        return x;
    }();
    return f;
}

using Counters = std::array<std::uint64_t, sizeof(NodeCounters) / sizeof(std::uint64_t)>;
static_assert(sizeof(NodeCounters) % sizeof(std::uint64_t) == 0);
VDC_NO_COVERAGE Counters counters_of(const ModuleNode& n) {
    Counters c;
    const NodeCounters nc = n.counters();
    std::memcpy(c.data(), &nc, sizeof nc);
    return c;
}

struct Snapshot {
    State state;
    std::uint16_t session;
    std::uint8_t address;
    std::uint32_t fault_bits;
    int commands;
    bool enabled, brake;
    double torque;
    bool operator==(const Snapshot&) const = default;
};

class Harness {
public:
    explicit Harness(std::uint8_t setup) : torque_mode_((setup & 1) != 0), keyed_((setup & 4) != 0) {
        const Fixture& f = fixture();
        cfg_.profile = (setup & 2) ? p::Profile::full32 : p::Profile::compact16;
        bus_.id = 1;
        bus_.bytes.fill(0x42);
        master_nonce_.fill(0x17);
        NodeIdentity id;
        id.name = p::fixed_text<32>(f.desc.name.c_str());
        id.serial = p::fixed_text<16>("SN-FUZZ");
        id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(f.text.data()), f.text.size()};
        id.descriptor_hash = descriptor_hash(f.text);
        NodeOptions o;  // the shipped defaults (watchdog 50 periods), but for what the setup picks
        o.controller = torque_mode_ ? ControllerMode::torque : ControllerMode::vdc;
        if (keyed_) {
            o.auth = bus_;
            o.identity = kModuleMac;
            o.identity_size = 6;
            o.nonce_seed.fill(0x99);
        }
        joint_.limit = f.desc.limits.torque;
        node_.emplace(f.desc, f.robot.control, id, o, joint_);
        joint_.node = &*node_;
        last_ = counters_of(*node_);
    }
    Harness(const Harness&) = delete;
    Harness& operator=(const Harness&) = delete;

    // Discovery, CONFIGURE, ENABLE and one A/B/D cycle, all from the master and tagged as it tags.
    void bring_up() {
        send_template(discovery(), false, true);
        check(send_template(configure(1, session_, 1000), true, true) == 1);
        learn_from_reply();
        check(send_template(command(p::StateCommandCode::enable, 1), true, true) == 1);
        check(node_->state() == State::enabled);
        ++cycle_;
        advance(1'000'000);
        check(send_template(a_request(cycle_, 1, 1), false, true) == 1);
        CommB b;
        b.gravity_up << 0.0, 0.0, 9.81;
        send_template(encode_b(b), false, true);
        send_template(encode_d(0.5), false, true);
    }

    // Keeps the state reached so far; restore() returns to it. The saved node is a copy bound to
    // the same joint_ (never called); the joint's state is saved beside it.
    void save() {
        saved_.emplace(Saved{*node_, joint_.j, joint_.commands, module_key_, known_, out_, last_replies_, last_,
                             session_, cycle_, sequence_, now_});
    }
    void restore() {
        const Saved& s = *saved_;
        node_.reset();
        node_.emplace(s.node);
        joint_.j = s.joint;
        joint_.commands = s.commands;
        module_key_ = s.module_key;
        known_ = s.known;
        out_ = s.out;
        last_replies_ = s.last_replies;
        last_ = s.last;
        session_ = s.session;
        cycle_ = s.cycle;
        sequence_ = s.sequence;
        now_ = arrived_ = s.now;
    }

    void run(Input& in) {
        while (in.more()) {
            const std::uint8_t h = in.u8();
            const bool unicast = (h & 0x08) != 0, from_master = (h & 0x10) != 0, tag = (h & 0x20) != 0;
            advance(std::int64_t(in.u8()) * 20'000 * (1 + (h >> 6)));  // up to 20 ms per record
            switch (h & 7) {
                case 0:
                case 1: {  // raw bytes, as received or with the CRC made right
                    std::vector<std::uint8_t> f(in.u8() + ((h & 0x40) ? 256u : 0u));
                    for (auto& b : f) b = in.u8();
                    if ((h & 7) == 1 && f.size() >= 8) {
                        const std::uint32_t crc = p::crc32c(std::span<const std::uint8_t>(f).first(f.size() - 4));
                        for (int i = 0; i < 4; ++i) f[f.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
                    }
                    send(f, unicast, from_master);
                    break;
                }
                case 2: {  // A for a cycle near the current one (or any), for some packages
                    const std::int8_t delta = static_cast<std::int8_t>(in.u8());
                    const std::uint8_t sel = in.u8();
                    const std::uint32_t c = (sel & 0x80) ? in.u16() | (std::uint32_t(in.u16()) << 16) : cycle_ + delta;
                    if (delta > 0 && !(sel & 0x80)) cycle_ = c;
                    const std::uint8_t first = (sel & 0x40) ? in.u8() : 1, count = (sel & 0x20) ? in.u8() : 1;
                    send_template(a_request(c, first, count), unicast, tag);
                    break;
                }
                case 3: {  // B of the current cycle with any numbers
                    CommB b;
                    for (int i = 0; i < 6; ++i) b.velocity[i] = in.value();
                    for (int i = 0; i < 6; ++i) b.required_velocity[i] = in.value();
                    b.required_joint_velocity = in.value();
                    for (int i = 0; i < 3; ++i) b.gravity_up[i] = in.value();
                    b.has_required_acceleration = (in.u8() & 1) != 0;
                    for (int i = 0; i < 6; ++i) b.required_acceleration[i] = in.value();
                    b.required_joint_acceleration = in.value();
                    send_template(encode_b(b), unicast, tag);
                    break;
                }
                case 4: {  // D of the current cycle: any double, as D_k or as the joint torque
                    const double v = (h & 0x40) ? in.f64() : in.value();
                    send_template((in.u8() & 1) ? encode_d_joint_torque(v) : encode_d(v), unicast, tag);
                    break;
                }
                case 5: {  // a state command, to the module, the group or another address
                    const std::uint8_t code = in.u8(), to = in.u8();
                    const std::uint8_t address = (to & 3) == 0 ? 1 : (to & 3) == 1 ? p::kBroadcast : to;
                    send_template(command(static_cast<p::StateCommandCode>(code % 6), address), unicast, tag);
                    break;
                }
                case 6: {  // CONFIGURE with any address, rate and session
                    const std::uint8_t a = in.u8();
                    const std::uint16_t rate = in.u16();
                    const std::uint16_t session = (a & 0x80) ? in.u16() : session_;
                    const bool accepted_before = node_->session() == session;
                    send_template(configure(a & 0x7f, session, rate), unicast, tag);
                    if (tag && !accepted_before) {
                        session_ = session;
                        learn_from_reply();
                    }
                    break;
                }
                case 7: {  // only time passes; sometimes the edge finds the queue empty
                    call_tick();
                    if (h & 0x80) call_drained();
                    if (h & 0x40) diagnostics(unicast, tag, in.u8());  // and an operator tool asks
                    break;
                }
            }
        }
    }

private:
    using Frame = std::vector<std::uint8_t>;

    Frame take(const p::Encoded& e) const {
        if (!e.ok()) return {};
        return Frame(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(e.length));
    }
    p::MessageContext ctx(std::uint32_t cycle) const { return {cycle, session_, 2, {}}; }
    Frame discovery() { return take(p::encode_discovery_request(buf_, {cycle_, 0, 1, {}}, cfg_.profile)); }
    Frame configure(std::uint8_t address, std::uint16_t session, std::uint32_t rate) {
        p::Configure c;
        c.address = address;
        c.profile = cfg_.profile;
        c.session = session;
        c.cycle_rate_hz = rate;
        c.scales = cfg_.scales;
        return take(p::encode_configure(buf_, {next_sequence(), 0, 1, {}}, cfg_.profile, 0, c));
    }
    Frame command(p::StateCommandCode code, std::uint8_t address) {
        return take(p::encode_state_command(buf_, ctx(next_sequence()), cfg_.profile, address, code));
    }
    Frame a_request(std::uint32_t cycle, std::uint8_t first, std::uint8_t count) {
        return take(p::encode_a_request(buf_, cfg_, ctx(cycle), first, count));
    }
    Frame encode_b(const CommB& b) { return take(p::encode_b(buf_, cfg_, ctx(cycle_), 1, std::span<const CommB>(&b, 1))); }
    Frame encode_d(double v) {
        const CommD d{v};
        return take(p::encode_d(buf_, cfg_, ctx(cycle_), 1, std::span<const CommD>(&d, 1)));
    }
    Frame encode_d_joint_torque(double v) {
        const p::JointTorqueCommand t{v};
        return take(p::encode_d_joint_torque(buf_, cfg_, ctx(cycle_), 1, std::span<const p::JointTorqueCommand>(&t, 1)));
    }
    // With a key, state commands and CONFIGURE carry the master's sequence, always forward.
    std::uint32_t next_sequence() { return keyed_ ? ++sequence_ : cycle_; }

    // Tags as vdc-master does: by the key its header calls for (docs/protocol.md §3.7).
    void tag_frame(Frame& f) const {
        if (f.size() < 4) return;
        p::Header h;
        h.type = static_cast<p::MsgType>(f[1]);
        h.address = f[3];
        const std::size_t length = f.size();
        f.resize(length + p::kNonceBytes + p::kAuthTagBytes);
        p::Encoded e;
        const p::KeyRole role = p::key_role(h);
        if (role == p::KeyRole::group) e = p::add_auth_tag(f, length, p::derive_group_key(bus_, session_, master_nonce_), kMasterMac);
        else if (role == p::KeyRole::module && module_key_) e = p::add_auth_tag(f, length, *module_key_, kMasterMac);
        else {
            const bool nonce = h.type == p::MsgType::configure || h.type == p::MsgType::state_command;
            e = p::add_auth_tag(f, length, bus_, kMasterMac, nonce ? &master_nonce_ : nullptr);
        }
        f.resize(e.ok() ? e.length : length);
    }

    // After an accepted, tagged CONFIGURE: the module's key from the nonce of its reply.
    void learn_from_reply() {
        if (!keyed_ || last_replies_ == 0) return;
        const std::span<const std::uint8_t> reply(out_[0].bytes.data(), out_[0].length);
        const auto v = p::decode_message(reply);
        if (!v.ok() || !p::carries_nonce(v.value)) return;
        const auto r = p::decode_status_report(v.value);
        if (!r.ok() || r.value.body.reason != p::ReportReason::configure_reply ||
            r.value.body.result != p::ReportResult::accepted)
            return;
        check(p::check_auth_tag(v.value, reply, bus_, kModuleMac) == p::AuthCheck::ok);
        module_key_ = p::derive_module_key(bus_, session_, master_nonce_, p::nonce_of(v.value));
        known_.push_back(*module_key_);
        known_.push_back(p::derive_group_key(bus_, session_, master_nonce_));
        if (known_.size() > 16) known_.erase(known_.begin(), known_.begin() + 2);
    }

    // DIAGNOSTICS_REQUEST (read-only): it changes nothing, and its answer says what the node is.
    void diagnostics(bool unicast, bool tag, std::uint8_t to) {
        call_tick();  // the watchdog's due work first (send() does it too): then nothing may change
        const Snapshot before = snapshot();
        const std::uint8_t address = (to & 3) == 0 ? 1 : (to & 3) == 1 ? p::kBroadcast : to;
        const std::uint32_t token = 0xD1A60000u | to;
        if (send_template(take(p::encode_diagnostics_request(buf_, {token, 0, 1, {}}, cfg_.profile, address)), unicast,
                          tag) == 0) {
            check(snapshot() == before);
            return;
        }
        check(snapshot() == before);
        const auto d = p::decode_diagnostics_reply(std::span<const std::uint8_t>(out_[0].bytes.data(), out_[0].length));
        check(d.ok() && d.value.header.cycle == token);
        check(d.value.body.state == wire_state(node_->state()) && d.value.body.fault_bits == node_->fault_bits() &&
              d.value.body.session == node_->session());
    }

    std::size_t send_template(Frame f, bool unicast, bool tag) {
        if (f.empty()) return 0;
        if (keyed_ && tag) tag_frame(f);
        return send(f, unicast, true);
    }

    // Whether `f` carries a valid tag of any key the master has held (its bus key, or any
    // session's group or module key): only such a frame may change anything.
    bool validly_tagged(std::span<const std::uint8_t> f) const {
        const auto v = p::decode_message(f);
        if (!v.ok()) return false;
        if (p::check_auth_tag(v.value, f, bus_, kMasterMac) == p::AuthCheck::ok) return true;
        for (const p::AuthKey& k : known_)
            if (p::check_auth_tag(v.value, f, k, kMasterMac) == p::AuthCheck::ok) return true;
        return false;
    }

    Snapshot snapshot() const {
        return {node_->state(), node_->session(), node_->address(), node_->fault_bits(), joint_.commands,
                joint_.j.enabled, joint_.j.brake, joint_.j.torque};
    }

    VDC_NO_COVERAGE void check_replies(std::size_t n) const {
        check(n <= out_.size());
        for (std::size_t i = 0; i < n; ++i) {
            check(out_[i].length > 0 && out_[i].length <= out_[i].bytes.size());
            const std::span<const std::uint8_t> r(out_[i].bytes.data(), out_[i].length);
            const auto v = p::decode_message(r);
            check(v.ok() && v.value.length == out_[i].length);
            if (keyed_) check(v.value.header.tag_length >= p::kAuthTagBytes);
        }
    }

    VDC_NO_COVERAGE void check_after(bool handled) {
        const Counters now = counters_of(*node_);
        for (std::size_t i = 0; i < now.size(); ++i) check(now[i] >= last_[i]);
        check(now[0] == last_[0] + (handled ? 1 : 0));  // NodeCounters::frames
        last_ = now;
        if (node_->state() != State::enabled) check(!joint_.j.enabled && joint_.j.brake && joint_.j.torque == 0.0);
    }

    std::size_t send(std::span<const std::uint8_t> f, bool unicast, bool from_master) {
        call_tick();  // time-driven checks first, so that the frame alone decides what follows
        const Snapshot before = snapshot();
        const bool may_change = !keyed_ || validly_tagged(f);
        const std::size_t width = 1 + (f.size() % out_.size());  // sometimes fewer buffers than replies
        const HandleResult r = node_->handle(f, now_, unicast, std::span(out_).first(width), from_master, kMasterMac,
                                                arrived_);
        last_replies_ = r.replies;
        check(r.replies <= width);
        check_replies(r.replies);
        check_after(true);
        note(r.replies);
        if (!may_change) check(snapshot() == before && r.replies == 0 && !r.accepted_configure);
        return r.replies;
    }

    void call_drained() {
        const std::size_t n = node_->queue_drained(now_, out_);
        check_replies(n);
        check_after(false);
        note(n);
    }

    void call_tick() {
        const std::size_t n = node_->tick(now_, out_);
        check_replies(n);
        check_after(false);
        note(n);
    }

    // With a transcript: every reply and the node's and joint's state after every call.
    VDC_NO_COVERAGE void note(std::size_t replies) {
        if (transcript_ == nullptr) return;
        for (std::size_t i = 0; i < replies; ++i)
            transcript_->insert(transcript_->end(), out_[i].bytes.begin(), out_[i].bytes.begin() + out_[i].length);
        const Snapshot s = snapshot();
        // Field by field: the struct's padding is not part of the state.
        const auto put = [this](const auto& v) {
            const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
            transcript_->insert(transcript_->end(), b, b + sizeof v);
        };
        put(s.state), put(s.session), put(s.address), put(s.fault_bits), put(s.commands), put(s.enabled), put(s.brake),
            put(s.torque);
        for (const std::uint64_t c : counters_of(*node_)) put(c);
    }

public:
    void record(std::vector<std::uint8_t>* t) { transcript_ = t; }

private:

    // A frame arrives when the time before its record's step began: after a step longer than a
    // period it has waited longer than one (the late-D path).
    void advance(std::int64_t ns) {
        arrived_ = now_;
        now_ += ns;
    }

    bool torque_mode_, keyed_;
    p::ProtocolConfig cfg_;
    p::AuthKey bus_{};
    p::Nonce master_nonce_{};
    std::optional<p::AuthKey> module_key_;
    std::vector<p::AuthKey> known_;
    RecordingJoint joint_;
    std::optional<ModuleNode> node_;  // in place: joint_.node points at it across restore()
    struct Saved {
        ModuleNode node;
        test::FakeJoint joint;
        int commands;
        std::optional<p::AuthKey> module_key;
        std::vector<p::AuthKey> known;
        std::array<ReplyFrame, kMaxRepliesPerCall> out;
        std::size_t last_replies;
        Counters last;
        std::uint16_t session;
        std::uint32_t cycle, sequence;
        std::int64_t now;
    };
    std::optional<Saved> saved_;
    std::vector<std::uint8_t>* transcript_ = nullptr;
    std::array<ReplyFrame, kMaxRepliesPerCall> out_{};
    std::array<std::uint8_t, 1600> buf_{};
    std::size_t last_replies_ = 0;
    Counters last_{};
    std::uint16_t session_ = 0x5A5A;
    std::uint32_t cycle_ = 100, sequence_ = 100;
    std::int64_t now_ = 1'000'000'000;
    std::int64_t arrived_ = now_;
};

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    (void)fixture();  // read the robot file once, before the first input
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1 || size > 4096) return 0;
    Input in{data, size};
    // One brought-up harness per setup (3 bits), made on first use.
    static std::array<std::unique_ptr<Harness>, 8> ready;
    const std::uint8_t setup = in.u8() & 7;
    if (!ready[setup]) {
        ready[setup] = std::make_unique<Harness>(setup);
        ready[setup]->bring_up();
        ready[setup]->save();
        // The saved state must be the bring-up's: the same records, from a node brought up and
        // from the copy restored after a run, give the same replies and states, call for call.
        std::array<std::uint8_t, 2048> probe;
        std::uint32_t x = 0x9E3779B9u ^ setup;
        for (auto& b : probe) b = static_cast<std::uint8_t>((x = x * 1664525u + 1013904223u) >> 24);
        std::vector<std::uint8_t> fresh_t, restored_t;
        Harness fresh(setup);
        fresh.bring_up();
        fresh.record(&fresh_t);
        Input a{probe.data(), probe.size()};
        fresh.run(a);
        Input used{probe.data() + 1, probe.size() - 1};
        ready[setup]->restore();
        ready[setup]->run(used);
        ready[setup]->restore();
        ready[setup]->record(&restored_t);
        Input b{probe.data(), probe.size()};
        ready[setup]->run(b);
        ready[setup]->record(nullptr);
        check(!fresh_t.empty() && fresh_t == restored_t);
    }
    Harness& h = *ready[setup];
    h.restore();
    h.run(in);
    return 0;
}
