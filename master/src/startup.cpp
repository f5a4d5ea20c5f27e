// The start-up steps that need no bus: ordering and checking the chain, building the runtime.
#include "vdcbus/master/startup.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "vdcbus/master/descriptor_compare.hpp"
#include "vdcbus/master/limits.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace vdc::master {
std::string label(const ModuleInfo& m) { return m.name + " (" + drv::to_string(m.station) + ")"; }

FixedText<24> station_text(const drv::Address& a) noexcept {
    FixedText<24> t;
    if (a.mac != drv::MacAddress{})
        t.format("{:02x}:{:02x}:{:02x}:{:02x}:{:02x}:{:02x}", a.mac[0], a.mac[1], a.mac[2], a.mac[3], a.mac[4], a.mac[5]);
    else if (a.can_id == drv::kCanMasterStation)
        t.append("CAN master");
    else if (a.can_id == 0x7F)
        t.append("CAN all nodes");
    else
        t.format("CAN node {}", a.can_id);
    return t;
}

FixedText<256> fault_names(std::uint32_t bits) noexcept {
    // proto::fault_text's names (tests/master checks both agree bit by bit).
    static constexpr const char* names[] = {"over_temperature", "over_current",   "encoder",    "supply",
                                            "cycle_watchdog",   "integrity",      "saturation", "configuration",
                                            "position_limit",   "velocity_limit", "joint_link", "non_finite"};
    FixedText<256> t;
    for (unsigned i = 0; i < 32; ++i) {
        if ((bits & (1u << i)) == 0) continue;
        if (!t.empty()) t.append("|");
        if (i < std::size(names))
            t.append(names[i]);
        else
            t.format("bit{}", i);
    }
    if (t.empty()) t.append("none");
    return t;
}

std::string descriptor_size_problem(bool known, std::uint32_t before, std::uint32_t now) {
    if (known && now != before)
        return "its descriptor's total length changed from " + std::to_string(before) + " to " + std::to_string(now) +
               " bytes between chunks";
    return "it announces a descriptor of " + std::to_string(now) + " bytes, more than the " +
           std::to_string(kMaxDescriptorBytes) + " a master reads (a broken or foreign module?)";
}


const char* to_string(Controller c) {
    switch (c) {
        case Controller::vdc: return "vdc";
        case Controller::ctc: return "ctc";
        case Controller::pid: return "pid";
    }
    return "?";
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

void assemble(std::vector<ModuleInfo>& modules, const std::optional<RobotDescription>& robot,
              bool bus_fixes_addresses) {
    for (std::size_t i = 0; i < modules.size(); ++i)
        for (std::size_t j = i + 1; j < modules.size(); ++j)
            if (modules[i].name == modules[j].name)
                throw MasterError(1, "two modules are named '" + modules[i].name + "': " + drv::to_string(modules[i].station) +
                                         " and " + drv::to_string(modules[j].station));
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
                throw MasterError(1, "module " + fm.name + " (" + drv::to_string(it->station) + "): descriptor differs from " +
                                         robot->source_file + " at key " + *diff);
            ordered.push_back(*it);
        }
        for (const auto& m : modules)
            if (std::none_of(file.begin(), file.end(), [&](const ModuleDescriptor& d) { return d.name == m.name; }))
                throw MasterError(1, "module " + label(m) + " is not in " + robot->source_file);
        modules = std::move(ordered);
    } else if (bus_fixes_addresses) {
        std::sort(modules.begin(), modules.end(),
                  [](const ModuleInfo& a, const ModuleInfo& b) { return a.bus_address < b.bus_address; });
    } else {
        std::sort(modules.begin(), modules.end(),
                  [](const ModuleInfo& a, const ModuleInfo& b) { return natural_less(a.name, b.name); });
    }
    for (std::size_t k = 0; k < modules.size(); ++k) {
        modules[k].address = static_cast<std::uint8_t>(k + 1);
        // On CAN the position must be the node id the module's identifiers already carry.
        if (bus_fixes_addresses && modules[k].bus_address != modules[k].address)
            throw MasterError(1, "module " + label(modules[k]) + " is at position " + std::to_string(k + 1) + " of " +
                                     (robot ? robot->source_file : std::string("the chain (ordered by node id)")) +
                                     " but has CAN node id " + std::to_string(modules[k].bus_address) +
                                     ": start its vdc-moduled with --node-id " + std::to_string(k + 1) +
                                     " (on CAN a module's node id is its position)");
    }
}

std::unique_ptr<MasterRuntime> make_runtime(const MasterOptions& o, const std::vector<ModuleInfo>& modules,
                                            std::uint16_t session, const drv::Address& group,
                                            std::size_t max_message_bytes) {
    auto rt = std::make_unique<MasterRuntime>();
    rt->group = group;
    rt->max_message_bytes = max_message_bytes;
    rt->one_package_per_message = o.bus == drv::BusKind::can;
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
        rt->station[k] = modules[k].station;
        rt->following_error[k] = modules[k].descriptor.limits.following_error;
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

}  // namespace vdc::master
