// One wait over many transports: the receive side of a host that serves several module nodes
// from one real-time thread. An epoll set of the transports' file descriptors, waited on until
// an absolute CLOCK_MONOTONIC deadline with nanosecond resolution (epoll_pwait2). Built at
// start-up; wait() neither allocates nor takes a lock.
#pragma once
#include <sys/epoll.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "vdcbus/drivers/transport.hpp"

namespace vdc::drv {

class WaitSet {
public:
    // Room for `capacity` descriptors (the events buffer is sized once here).
    explicit WaitSet(std::size_t capacity);
    ~WaitSet();
    WaitSet(const WaitSet&) = delete;
    WaitSet& operator=(const WaitSet&) = delete;

    // Watch `fd` for input; `tag` comes back from wait() when it is readable. Throws
    // TransportError on failure (a full set is invalid_config).
    void add(int fd, std::uint32_t tag);
    // Stop watching `fd` (a node closed inside its host). Never fails for a watched fd.
    void remove(int fd) noexcept;
    std::size_t size() const noexcept { return watched_; }

    // Wait until at least one descriptor is readable or `deadline` passes. Writes the tags of
    // the readable ones into `ready` (at most ready.size()) and returns how many; 0 when the
    // deadline passed, -errno on error. EINTR is retried with the time left.
    int wait(MonoNs deadline, std::span<std::uint32_t> ready) noexcept;

private:
    int epfd_ = -1;
    std::size_t watched_ = 0;
    std::vector<epoll_event> events_;
};

}  // namespace vdc::drv
