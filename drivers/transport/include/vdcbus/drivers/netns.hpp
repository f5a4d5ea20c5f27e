// Open sockets inside another network namespace from one process. A network namespace is a
// property of each thread (setns(2) with CLONE_NEWNET changes only the caller), and a socket
// stays in the namespace it was created in for good. So a host that serves several module
// nodes, each on its own bus interface in its own namespace (vdc-hil's topology), enters each
// namespace just long enough to open that node's transport, then returns to its own.
#pragma once
#include <string>

namespace vdc::drv {

// Enters a named namespace (`ip netns add NAME`, i.e. /run/netns/NAME, or an absolute path to
// a namespace file such as /proc/PID/ns/net) for the calling thread and restores the thread's
// previous namespace on destruction. Throws TransportError (no_such_interface when the
// namespace does not exist, not_permitted without CAP_SYS_ADMIN, system otherwise).
class NetnsScope {
public:
    explicit NetnsScope(const std::string& name_or_path);
    ~NetnsScope();
    NetnsScope(const NetnsScope&) = delete;
    NetnsScope& operator=(const NetnsScope&) = delete;

private:
    int previous_ = -1;
};

// /run/netns/NAME for a plain name, the argument itself for a path.
std::string netns_path(const std::string& name_or_path);

}  // namespace vdc::drv
