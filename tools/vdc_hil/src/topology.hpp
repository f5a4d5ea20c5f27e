// The bus of one vdc-hil run: a Linux bridge in the root namespace and one network namespace
// per module plus one for the master, each joined to the bridge by a veth pair (inside end
// "vdcbus0", MTU 1500, IPv6 off to keep the bus quiet). Built with iproute2; the destructor
// (and teardown()) removes everything it created, whatever state building stopped in.
#pragma once
#include <sys/types.h>

#include <string>
#include <vector>

namespace vdc::hil {

class Topology {
public:
    // Builds the bus for `modules` modules; throws std::runtime_error naming the failing
    // command (what was already built is removed first).
    Topology(pid_t owner, std::string bridge, int modules);
    Topology(const Topology&) = delete;
    Topology& operator=(const Topology&) = delete;
    ~Topology();

    // Removes the namespaces (their veth ends and so the root-side ends go with them), the
    // root-side links and the bridge. Idempotent. Returns the problems met (empty = clean).
    std::vector<std::string> teardown();

    // One more station on the bridge: namespace `ns` holding "vdcbus0", its peer `host_link` a
    // bridge port. `learning` false: the bridge does not learn source MACs on that port (a
    // station sending with another station's MAC then does not move that MAC's entry here).
    // Removed by teardown() with the rest. Throws std::runtime_error naming the failing command.
    void add_station(const std::string& ns, const std::string& host_link, bool learning);

    // --impair: `host_link` (a station's root-side end) leaves the bridge, and a new veth pair
    // `forwarder_link` = `bridge_port` takes its place, bridge_port the bridge port; a forwarder
    // then carries the frames between host_link and forwarder_link. Removed by teardown().
    // Throws std::runtime_error naming the failing command.
    void insert_forwarder(const std::string& host_link, const std::string& forwarder_link, const std::string& bridge_port);

    const std::string& bridge() const noexcept { return bridge_; }
    std::string master_ns() const;
    std::string module_ns(int k) const;
    const std::vector<std::string>& namespaces() const noexcept { return namespaces_; }

private:
    void build(int modules);
    void add_namespace(const std::string& ns, const std::string& host_link);

    pid_t owner_;
    std::string bridge_;
    bool bridge_created_ = false;
    std::vector<std::string> namespaces_;
    std::vector<std::string> host_links_;
};

// `ip netns exec NS argv...`
std::vector<std::string> in_namespace(const std::string& ns, std::vector<std::string> argv);

}  // namespace vdc::hil
