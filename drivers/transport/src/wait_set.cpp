#include "vdcbus/drivers/wait_set.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <ctime>

namespace vdc::drv {

WaitSet::WaitSet(std::size_t capacity) : events_(std::max<std::size_t>(capacity, 1)) {
    epfd_ = ::epoll_create1(EPOLL_CLOEXEC);
    if (epfd_ < 0) throw_system("epoll_create1", errno);
}

WaitSet::~WaitSet() {
    if (epfd_ >= 0) ::close(epfd_);
}

void WaitSet::add(int fd, std::uint32_t tag) {
    if (watched_ >= events_.size())
        throw TransportError(TransportError::Kind::invalid_config, ENOSPC,
                             "WaitSet: already watching " + std::to_string(watched_) +
                                 " descriptors, its capacity");
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u32 = tag;
    if (::epoll_ctl(epfd_, EPOLL_CTL_ADD, fd, &ev) != 0) throw_system("epoll_ctl(ADD)", errno);
    ++watched_;
}

void WaitSet::remove(int fd) noexcept {
    if (::epoll_ctl(epfd_, EPOLL_CTL_DEL, fd, nullptr) == 0 && watched_ > 0) --watched_;
}

int WaitSet::wait(MonoNs deadline, std::span<std::uint32_t> ready) noexcept {
    const int max_events = static_cast<int>(std::min(ready.size(), events_.size()));
    if (max_events == 0) return -EINVAL;
    for (;;) {
        const MonoNs left = deadline - rt::now_ns();
        if (left <= 0) return 0;
        timespec ts{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
        const int r = ::epoll_pwait2(epfd_, events_.data(), max_events, &ts, nullptr);
        if (r > 0) {
            for (int i = 0; i < r; ++i) ready[static_cast<std::size_t>(i)] = events_[static_cast<std::size_t>(i)].data.u32;
            return r;
        }
        if (r == 0) continue;  // woken a little early (timer slack): never report a timeout early
        if (errno != EINTR) return -errno;
    }
}

}  // namespace vdc::drv
