#include "topology.hpp"

#include <fstream>
#include <stdexcept>

#include "naming.hpp"
#include "process.hpp"

namespace vdc::hil {
namespace {

void write_proc(const std::string& path, const std::string& value) {
    std::ofstream f(path);
    f << value;
    f.close();
    if (!f) throw std::runtime_error("cannot write " + path);
}

}  // namespace

std::vector<std::string> in_namespace(const std::string& ns, std::vector<std::string> argv) {
    std::vector<std::string> v{"ip", "netns", "exec", ns};
    v.insert(v.end(), argv.begin(), argv.end());
    return v;
}

Topology::Topology(pid_t owner, std::string bridge, int modules) : owner_(owner), bridge_(std::move(bridge)) {
    try {
        build(modules);
    } catch (...) {
        teardown();
        throw;
    }
}

Topology::~Topology() { teardown(); }

std::string Topology::master_ns() const { return master_namespace(owner_); }
std::string Topology::module_ns(int k) const { return module_namespace(owner_, k); }

void Topology::build(int modules) {
    // nf_call_* 0: our frames are not IP, so the br_netfilter hooks (on when the module is
    // loaded) would only add work to every forwarded frame.
    run_checked({"ip", "link", "add", bridge_, "type", "bridge", "stp_state", "0", "mcast_snooping", "0",
                 "nf_call_iptables", "0", "nf_call_ip6tables", "0", "nf_call_arptables", "0"});
    bridge_created_ = true;
    // The alias marks the bridge as this run's, so a later run can tell our debris from a
    // bridge somebody else made.
    run_checked({"ip", "link", "set", bridge_, "alias", bridge_alias(owner_)});
    write_proc("/proc/sys/net/ipv6/conf/" + bridge_ + "/disable_ipv6", "1");
    run_checked({"ip", "link", "set", bridge_, "mtu", "1500", "up"});
    add_namespace(master_namespace(owner_), master_host_link(owner_));
    for (int k = 1; k <= modules; ++k) add_namespace(module_namespace(owner_, k), module_host_link(owner_, k));
}

void Topology::add_namespace(const std::string& ns, const std::string& host_link) {
    run_checked({"ip", "netns", "add", ns});
    namespaces_.push_back(ns);
    // IPv6 off before the link exists, so it never sends router solicitations or MLD reports.
    run_checked(in_namespace(ns, {"sysctl", "-q", "-w", "net.ipv6.conf.all.disable_ipv6=1",
                                  "net.ipv6.conf.default.disable_ipv6=1"}));
    run_checked({"ip", "link", "add", host_link, "mtu", "1500", "type", "veth", "peer", "name", bus_interface, "mtu",
                 "1500", "netns", ns});
    host_links_.push_back(host_link);
    write_proc("/proc/sys/net/ipv6/conf/" + host_link + "/disable_ipv6", "1");
    run_checked({"ip", "link", "set", host_link, "master", bridge_, "up"});
    run_checked({"ip", "-n", ns, "link", "set", "lo", "up"});
    run_checked({"ip", "-n", ns, "link", "set", bus_interface, "up"});
}

void Topology::add_station(const std::string& ns, const std::string& host_link, bool learning) {
    add_namespace(ns, host_link);
    if (!learning) run_checked({"ip", "link", "set", "dev", host_link, "type", "bridge_slave", "learning", "off"});
}

void Topology::insert_forwarder(const std::string& host_link, const std::string& forwarder_link,
                                const std::string& bridge_port) {
    run_checked({"ip", "link", "add", forwarder_link, "mtu", "1500", "type", "veth", "peer", "name", bridge_port, "mtu",
                 "1500"});
    host_links_.push_back(forwarder_link);  // deleting it deletes its peer
    for (const auto& l : {forwarder_link, bridge_port}) write_proc("/proc/sys/net/ipv6/conf/" + l + "/disable_ipv6", "1");
    run_checked({"ip", "link", "set", bridge_port, "master", bridge_, "up"});
    run_checked({"ip", "link", "set", forwarder_link, "up"});
    run_checked({"ip", "link", "set", host_link, "nomaster"});
}

std::vector<std::string> Topology::teardown() {
    std::vector<std::string> problems;
    for (auto it = namespaces_.rbegin(); it != namespaces_.rend(); ++it) {
        auto r = run_command({"ip", "netns", "del", *it});
        if (!r.status.ok()) problems.push_back("ip netns del " + *it + ": " + r.output);
    }
    namespaces_.clear();
    // Deleting a namespace destroys its veth end and with it the peer, asynchronously: a link
    // still here is either on its way out or one whose namespace was never made. Gone is fine.
    for (const auto& l : host_links_) {
        std::ifstream probe("/sys/class/net/" + l + "/ifindex");
        if (!probe) continue;
        auto r = run_command({"ip", "link", "del", l});
        std::ifstream again("/sys/class/net/" + l + "/ifindex");
        if (!r.status.ok() && again) problems.push_back("ip link del " + l + ": " + r.output);
    }
    host_links_.clear();
    if (bridge_created_) {
        auto r = run_command({"ip", "link", "del", bridge_});
        if (!r.status.ok()) problems.push_back("ip link del " + bridge_ + ": " + r.output);
        bridge_created_ = false;
    }
    return problems;
}

}  // namespace vdc::hil
