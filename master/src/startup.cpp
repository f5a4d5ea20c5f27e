// Start-up over the bus: discovery → descriptor read → assembly → configure → (enable).
#include "vdcbus/master/startup.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>

#include "vdcbus/master/descriptor_compare.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::master {
namespace {
using proto::MsgType;

constexpr std::uint16_t kMasterIdle = 1;  // header status bits 0-2 of the master

std::int64_t after(double seconds) { return rt::now_ns() + static_cast<std::int64_t>(seconds * 1e9); }

std::string label(const ModuleInfo& m) { return m.name + " (" + drv::to_string(m.mac) + ")"; }

// Receive frames until one satisfies `accept` (it returns true) or the deadline passes.
template <class F>
bool wait_for(Bus& bus, std::int64_t deadline, F&& accept) {
    std::array<std::uint8_t, kFrameBytes> buf{};
    for (;;) {
        drv::Received r;
        const drv::Status s = bus.transport.receive(buf, deadline, r);
        if (s == drv::Status::timed_out) return false;
        if (s == drv::Status::ok && accept(std::span<const std::uint8_t>(buf.data(), r.length), r)) return true;
        if (rt::now_ns() >= deadline) return false;
    }
}

void send_or_throw(Bus& bus, const drv::Address& to, std::span<const std::uint8_t> frame, const char* what) {
    const drv::Status s = bus.transport.send(to, frame);
    if (s != drv::Status::ok)
        throw MasterError(1, std::string("sending ") + what + " failed: " + drv::to_string(s));
}
}  // namespace

const char* to_string(Controller c) {
    switch (c) {
        case Controller::vdc: return "vdc";
        case Controller::ctc: return "ctc";
        case Controller::pid: return "pid";
    }
    return "?";
}

std::vector<ModuleInfo> discover(Bus& bus, const MasterOptions& o, std::size_t expected) {
    std::map<drv::MacAddress, ModuleInfo> found;
    std::array<std::uint8_t, kFrameBytes> tx{};
    for (int attempt = 1; attempt <= std::max(1, o.discovery_attempts); ++attempt) {
        const auto enc = proto::encode_discovery_request(tx, {0, 0, kMasterIdle}, o.profile);
        send_or_throw(bus, bus.group, std::span<const std::uint8_t>(tx.data(), enc.length), "DISCOVERY_REQUEST");
        const std::int64_t deadline = after(o.discovery_window_s);
        wait_for(bus, deadline, [&](std::span<const std::uint8_t> msg, const drv::Received& r) {
            const auto d = proto::decode_discovery_reply(msg);
            if (!d.ok()) return false;
            ModuleInfo m;
            m.name.assign(d.value.body.name.data(), proto::fixed_text_length(d.value.body.name));
            m.serial.assign(d.value.body.serial.data(), proto::fixed_text_length(d.value.body.serial));
            m.mac = r.source.mac;
            found.emplace(m.mac, std::move(m));
            return false;  // keep listening for the whole window
        });
        if (o.verbose)
            std::fprintf(stderr, "vdc-master: discovery attempt %d: %zu module(s) answered\n", attempt, found.size());
        if (expected == 0 || found.size() >= expected) break;
    }
    if (expected != 0 && found.size() != expected)
        throw MasterError(1, "discovery: " + std::to_string(found.size()) + " module(s) answered, expected " +
                                 std::to_string(expected) + " (check the daemons, the interface and --modules)");
    if (found.empty()) throw MasterError(1, "discovery: no module answered on the bus");
    std::vector<ModuleInfo> out;
    for (auto& [mac, m] : found) out.push_back(std::move(m));
    return out;
}

void read_descriptor(Bus& bus, const MasterOptions& o, ModuleInfo& m) {
    std::array<std::uint8_t, kFrameBytes> tx{};
    std::string text;
    std::uint32_t total = 0;
    bool have_total = false;
    const drv::Address to{m.mac, 0};
    while (!have_total || text.size() < total) {
        const std::uint32_t offset = static_cast<std::uint32_t>(text.size());
        bool got = false;
        for (int attempt = 0; attempt < std::max(1, o.management_retries) && !got; ++attempt) {
            const auto enc = proto::encode_descriptor_read_request(tx, {0, 0, kMasterIdle}, o.profile, m.address,
                                                                   {offset, o.descriptor_chunk});
            send_or_throw(bus, to, std::span<const std::uint8_t>(tx.data(), enc.length), "DESCRIPTOR_READ_REQUEST");
            got = wait_for(bus, after(o.management_timeout_s), [&](std::span<const std::uint8_t> msg, const drv::Received& r) {
                if (r.source.mac != m.mac) return false;
                const auto d = proto::decode_descriptor_read_reply(msg);
                if (!d.ok() || d.value.body.offset != offset) return false;
                total = d.value.body.total_length;
                have_total = true;
                text.append(reinterpret_cast<const char*>(d.value.body.chunk.data()), d.value.body.chunk.size());
                return true;
            });
        }
        if (!got)
            throw MasterError(1, "module " + label(m) + ": no DESCRIPTOR_READ_REPLY for offset " + std::to_string(offset) +
                                     " after " + std::to_string(o.management_retries) + " tries");
        if (have_total && text.size() < total && text.size() == offset)
            throw MasterError(1, "module " + label(m) + ": empty descriptor chunk at offset " + std::to_string(offset));
    }
    m.descriptor_text = text;
    try {
        m.descriptor = parse_module_yaml(text, "descriptor of module " + label(m));
    } catch (const std::exception& e) {
        throw MasterError(1, e.what());
    }
    if (m.descriptor.name != m.name)
        throw MasterError(1, "module " + label(m) + ": descriptor names it '" + m.descriptor.name + "'");
}

bool natural_less(const std::string& a, const std::string& b) {
    std::size_t i = 0, j = 0;
    while (i < a.size() && j < b.size()) {
        if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
            std::size_t ie = i, je = j;
            while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
            while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
            std::string da = a.substr(i, ie - i), db = b.substr(j, je - j);
            da.erase(0, std::min(da.find_first_not_of('0'), da.size()));
            db.erase(0, std::min(db.find_first_not_of('0'), db.size()));
            if (da.size() != db.size()) return da.size() < db.size();
            if (da != db) return da < db;
            i = ie;
            j = je;
        } else {
            if (a[i] != b[j]) return a[i] < b[j];
            ++i;
            ++j;
        }
    }
    return a.size() - i < b.size() - j;
}

void assemble(std::vector<ModuleInfo>& modules, const std::optional<RobotDescription>& robot) {
    for (std::size_t i = 0; i < modules.size(); ++i)
        for (std::size_t j = i + 1; j < modules.size(); ++j)
            if (modules[i].name == modules[j].name)
                throw MasterError(1, "two modules are named '" + modules[i].name + "': " + drv::to_string(modules[i].mac) +
                                         " and " + drv::to_string(modules[j].mac));
    if (modules.size() > kMaxModules)
        throw MasterError(1, std::to_string(modules.size()) + " modules answered; vdc-master drives at most " +
                                 std::to_string(kMaxModules));
    if (robot) {
        const auto& file = robot->modules;
        std::vector<ModuleInfo> ordered;
        for (const auto& fm : file) {
            auto it = std::find_if(modules.begin(), modules.end(), [&](const ModuleInfo& m) { return m.name == fm.name; });
            if (it == modules.end())
                throw MasterError(1, "module " + fm.name + " of " + robot->source_file + " did not answer discovery");
            if (auto diff = first_difference(it->descriptor, fm))
                throw MasterError(1, "module " + fm.name + " (" + drv::to_string(it->mac) + "): descriptor differs from " +
                                         robot->source_file + " at key " + *diff);
            ordered.push_back(*it);
        }
        for (const auto& m : modules)
            if (std::none_of(file.begin(), file.end(), [&](const ModuleDescriptor& d) { return d.name == m.name; }))
                throw MasterError(1, "module " + label(m) + " is not in " + robot->source_file);
        modules = std::move(ordered);
    } else {
        std::sort(modules.begin(), modules.end(),
                  [](const ModuleInfo& a, const ModuleInfo& b) { return natural_less(a.name, b.name); });
    }
    for (std::size_t k = 0; k < modules.size(); ++k) modules[k].address = static_cast<std::uint8_t>(k + 1);
}

std::unique_ptr<MasterRuntime> make_runtime(Bus& bus, const MasterOptions& o, const std::vector<ModuleInfo>& modules,
                                            std::uint16_t session) {
    auto rt = std::make_unique<MasterRuntime>();
    rt->transport = &bus.transport;
    rt->group = bus.group;
    if (o.robot) rt->proto = o.robot->protocol;
    rt->proto.profile = o.profile;
    rt->session = session;
    rt->controller = o.controller;
    rt->n = modules.size();
    rt->hold_cycles = o.hold_cycles;
    rt->period_ns = static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz));
    rt->a_budget_ns = static_cast<std::int64_t>(o.a_deadline_fraction * static_cast<double>(rt->period_ns));
    rt->c_budget_ns = static_cast<std::int64_t>(o.c_deadline_fraction * static_cast<double>(rt->period_ns));
    std::vector<ModuleKinematics> kin;
    std::vector<ModuleDescriptor> desc;
    for (std::size_t k = 0; k < modules.size(); ++k) {
        rt->mac[k] = modules[k].mac;
        kin.push_back(kinematics_of(modules[k].descriptor));
        desc.push_back(modules[k].descriptor);
    }
    const Vec3 gravity = o.robot ? o.robot->gravity : Vec3(0.0, 0.0, -9.81);
    const Pose base = o.robot ? o.robot->base_mount : Pose{};
    const double lambda = o.robot ? o.robot->control.lambda : ControlGains{}.lambda;
    rt->chain = make_chain_model(kin, gravity, base, lambda);
    rt->chain_data = make_chain_data(rt->chain);
    try {
        rt->trajectory.emplace(o.trajectory, rt->n);
    } catch (const std::invalid_argument& e) {
        throw MasterError(2, e.what());
    }
    const double dt = 1.0 / o.rate_hz;
    // The corner must stay below Nyquist; 0.4·rate keeps the bilinear pre-warp finite.
    const double qd_cutoff = std::min(o.velocity_cutoff_hz, 0.4 / dt);
    for (std::size_t k = 0; k < rt->n; ++k) rt->qd_filter[k].configure(qd_cutoff, dt);
    if (o.controller == Controller::pid) rt->pid.emplace(o.pid, desc);
    if (o.controller == Controller::ctc) rt->ctc.emplace(o.ctc, desc, base, gravity);
    rt->a_replies.reset(rt->n);
    rt->c_replies.reset(rt->n);
    return rt;
}

void configure_all(Bus& bus, const MasterOptions& o, const MasterRuntime& rt, const std::vector<ModuleInfo>& modules) {
    std::array<std::uint8_t, kFrameBytes> tx{};
    const auto rate = static_cast<std::uint32_t>(std::llround(o.rate_hz));
    for (const auto& m : modules) {
        const proto::Configure cfg{m.address, rt.proto.profile, rt.session, rate, rt.proto.scales};
        bool accepted = false, answered = false;
        for (int attempt = 0; attempt < std::max(1, o.management_retries) && !answered; ++attempt) {
            const auto enc = proto::encode_configure(tx, {0, 0, kMasterIdle}, o.profile, proto::kUnconfigured, cfg);
            send_or_throw(bus, {m.mac, 0}, std::span<const std::uint8_t>(tx.data(), enc.length), "CONFIGURE");
            answered = wait_for(bus, after(o.management_timeout_s), [&](std::span<const std::uint8_t> msg, const drv::Received& r) {
                if (r.source.mac != m.mac) return false;
                const auto d = proto::decode_status_report(msg);
                if (!d.ok() || d.value.body.reason != proto::ReportReason::configure_reply) return false;
                accepted = d.value.body.result == proto::ReportResult::accepted;
                return true;
            });
        }
        if (!answered) throw MasterError(1, "module " + label(m) + ": no reply to CONFIGURE");
        if (!accepted) throw MasterError(1, "module " + label(m) + ": rejected CONFIGURE (address " +
                                                std::to_string(m.address) + ", " + std::to_string(rate) + " Hz)");
    }
}

std::vector<std::string> command_all(Bus& bus, const MasterOptions& o, const MasterRuntime& rt,
                                     const std::vector<ModuleInfo>& modules, proto::StateCommandCode cmd,
                                     double timeout_s) {
    // One broadcast, then collect one STATUS_REPORT per module (fast: the modules' watchdogs
    // start with enable, so the first cycle follows right after).
    std::array<std::uint8_t, kFrameBytes> tx{};
    const auto enc = proto::encode_state_command(tx, {rt.cycle, rt.session, kMasterIdle}, o.profile, proto::kBroadcast, cmd);
    std::vector<int> state(modules.size(), -1);  // -1 no answer, 0 rejected, 1 accepted
    if (bus.transport.send(bus.group, std::span<const std::uint8_t>(tx.data(), enc.length)) == drv::Status::ok) {
        std::size_t answered = 0;
        wait_for(bus, after(timeout_s), [&](std::span<const std::uint8_t> msg, const drv::Received& r) {
            const auto d = proto::decode_status_report(msg);
            if (!d.ok() || d.value.body.reason != proto::ReportReason::state_command_reply) return false;
            for (std::size_t k = 0; k < modules.size(); ++k)
                if (modules[k].mac == r.source.mac && state[k] < 0) {
                    state[k] = d.value.body.result == proto::ReportResult::accepted ? 1 : 0;
                    ++answered;
                }
            return answered == modules.size();
        });
    }
    std::vector<std::string> bad;
    for (std::size_t k = 0; k < modules.size(); ++k)
        if (state[k] != 1) bad.push_back(modules[k].name + (state[k] < 0 ? " (no answer)" : " (rejected)"));
    return bad;
}

}  // namespace vdc::master
