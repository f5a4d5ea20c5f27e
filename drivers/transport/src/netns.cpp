#include "vdcbus/drivers/netns.hpp"

#include <fcntl.h>
#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>

#include "vdcbus/drivers/transport.hpp"

namespace vdc::drv {

std::string netns_path(const std::string& name_or_path) {
    if (name_or_path.find('/') != std::string::npos) return name_or_path;
    return "/run/netns/" + name_or_path;
}

NetnsScope::NetnsScope(const std::string& name_or_path) {
    if (name_or_path.empty())
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "network namespace: empty name (see `ip netns list`)");
    const std::string path = netns_path(name_or_path);
    previous_ = ::open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC);
    if (previous_ < 0) throw_system("open /proc/thread-self/ns/net", errno);
    const int target = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (target < 0) {
        const int e = errno;
        ::close(previous_);
        if (e == ENOENT)
            throw TransportError(TransportError::Kind::no_such_interface, e,
                                 "no network namespace '" + name_or_path + "' (" + path +
                                     "): list them with `ip netns list`");
        if (e == EACCES || e == EPERM) throw_not_permitted("opening network namespace " + path, e);
        throw_system("open " + path, e);
    }
    if (::setns(target, CLONE_NEWNET) != 0) {
        const int e = errno;
        ::close(target);
        ::close(previous_);
        if (e == EPERM)
            throw TransportError(TransportError::Kind::not_permitted, e,
                                 "entering network namespace " + path + ": not permitted (needs CAP_SYS_ADMIN: run "
                                 "as root)");
        throw_system("setns " + path, e);
    }
    ::close(target);
}

NetnsScope::~NetnsScope() {
    // Returning to the namespace we came from cannot fail for a thread that just left it; if it
    // somehow does, this thread would open later sockets in the wrong namespace: stop hard.
    if (::setns(previous_, CLONE_NEWNET) != 0) std::abort();
    ::close(previous_);
}

}  // namespace vdc::drv
