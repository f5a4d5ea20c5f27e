// The stream's client library (vdcbus/stream/stream_client.hpp); the lines are
// stream_protocol.hpp's.
#include "vdcbus/stream/stream_client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

#include "vdcbus/master/stream_protocol.hpp"

namespace vdc::stream {
namespace {
using Clock = std::chrono::steady_clock;

int remaining_ms(Clock::time_point until) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
    return left > 0 ? static_cast<int>(left) : 0;
}
}  // namespace

StreamClient::StreamClient(const std::string& path, std::chrono::milliseconds wait) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path.empty() || path.size() >= sizeof(addr.sun_path)) throw StreamError(path + ": not a socket path");
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    const auto until = Clock::now() + wait;
    for (;;) {
        fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (fd_ < 0) throw StreamError(std::string("socket: ") + std::strerror(errno));
        if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) break;
        const int e = errno;
        ::close(fd_);
        fd_ = -1;
        if ((e != ENOENT && e != ECONNREFUSED) || Clock::now() >= until)
            throw StreamError(path + ": " + std::strerror(e));
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    open_ = true;
    const std::string hello = std::string(master::kStreamMagic) + " " + std::to_string(master::kStreamVersion) + "\n";
    if (::send(fd_, hello.data(), hello.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(hello.size()))
        throw StreamError(path + ": cannot send the hello");
    const auto answer_until = Clock::now() + std::max(wait, std::chrono::milliseconds(1000));
    while (info_.version == 0 || info_.limits.size() < info_.joints) {
        if (!read_some(remaining_ms(answer_until)))
            throw StreamError(path + ": the master closed the connection" + (error_.empty() ? "" : ": " + error_));
        if (Clock::now() >= answer_until && (info_.version == 0 || info_.limits.size() < info_.joints))
            throw StreamError(path + ": no answer to the hello in time");
    }
}

StreamClient::~StreamClient() { close(); }

void StreamClient::close() noexcept {
    if (fd_ < 0) return;
    if (open_) (void)!::send(fd_, "BYE\n", 4, MSG_NOSIGNAL);
    ::close(fd_);
    fd_ = -1;
    open_ = false;
}

bool StreamClient::read_some(int timeout_ms) {
    if (!open_) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return true;
    char buf[8192];
    for (;;) {
        const ssize_t r = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
        if (r > 0) {
            in_.append(buf, static_cast<std::size_t>(r));
            continue;
        }
        if (r == 0 || (errno != EAGAIN && errno != EINTR)) open_ = false;
        break;
    }
    std::size_t from = 0;
    for (std::size_t nl; (nl = in_.find('\n', from)) != std::string::npos; from = nl + 1)
        handle(in_.substr(from, nl - from));
    in_.erase(0, from);
    return open_;
}

void StreamClient::handle(const std::string& line) {
    const master::ServerLine l = master::parse_server_line(line);
    switch (l.kind) {
        case master::ServerLine::hello:
            info_.version = master::kStreamVersion;
            info_.joints = static_cast<std::size_t>(l.numbers[0]);
            info_.rate_hz = l.numbers[1];
            info_.timeout_s = l.numbers[2];
            info_.max_step = l.numbers[3];
            info_.max_velocity_step = l.numbers[4];
            info_.max_acceleration = l.numbers[5];
            break;
        case master::ServerLine::limit:
            info_.limits.push_back({l.numbers[1], l.numbers[2], l.numbers[3], l.numbers[4]});
            break;
        case master::ServerLine::state: state_ = ArmState{l.text, l.numbers.empty() ? 0.0 : l.numbers[0],
                                                          std::vector<double>(l.numbers.begin() + (l.numbers.empty() ? 0 : 1), l.numbers.end())};
            break;
        case master::ServerLine::ack: replies_.push_back({Reply::ack, l.seq, {}}); break;
        case master::ServerLine::skip: replies_.push_back({Reply::skip, l.seq, {}}); break;
        case master::ServerLine::reject: replies_.push_back({Reply::reject, l.seq, l.text}); break;
        case master::ServerLine::error: error_ = l.text; break;
        case master::ServerLine::unknown: break;  // a later minor addition: ignored
    }
}

bool StreamClient::poll(std::chrono::milliseconds timeout) { return read_some(static_cast<int>(timeout.count())); }

ArmState StreamClient::wait_for_pose(std::chrono::milliseconds timeout) {
    const auto until = Clock::now() + timeout;
    while (!(state_ && !state_->q.empty())) {
        if (!read_some(std::min(remaining_ms(until), 50)))
            throw StreamError("the master closed the connection" + (error_.empty() ? "" : ": " + error_));
        if (Clock::now() >= until && !(state_ && !state_->q.empty())) throw StreamError("no pose from the master in time");
    }
    return *state_;
}

std::uint64_t StreamClient::send(double t_s, std::span<const JointTarget> targets) {
    if (!open_) throw StreamError("the master closed the connection" + (error_.empty() ? "" : ": " + error_));
    if (targets.size() != info_.joints)
        throw StreamError(std::to_string(targets.size()) + " targets for " + std::to_string(info_.joints) + " joints");
    master::StreamSetpoint sp;
    sp.seq = ++seq_;
    sp.t_s = t_s;
    sp.n = static_cast<std::uint32_t>(targets.size());
    for (std::size_t k = 0; k < targets.size(); ++k) sp.joint[k] = {targets[k].q, targets[k].qd, targets[k].qdd};
    const std::string line = master::format_setpoint(sp);
    std::size_t done = 0;
    while (done < line.size()) {
        const ssize_t w = ::send(fd_, line.data() + done, line.size() - done, MSG_NOSIGNAL);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            open_ = false;
            throw StreamError(std::string("send: ") + std::strerror(errno));
        }
        done += static_cast<std::size_t>(w);
    }
    return sp.seq;
}

std::vector<Reply> StreamClient::take_replies() {
    std::vector<Reply> r;
    r.swap(replies_);
    return r;
}

}  // namespace vdc::stream
