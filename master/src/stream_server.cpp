// The stream's socket thread (stream_server.hpp, docs/streaming.md).
#include "vdcbus/master/stream_server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <optional>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "vdcbus/master/stream_check.hpp"
#include "vdcbus/master/stream_protocol.hpp"

namespace vdc::master {

struct StreamServer::Client {
    int fd = -1;
    std::uint32_t id = 0;
    std::string in, out;
    bool hello = false;     // its hello line was read
    bool answered = false;  // and answered (once configured)
    bool closing = false;   // close once `out` is written
    std::optional<StreamValidator> validator;
};

namespace {
// A client that reads nothing is dropped before the master buffers more than this for it.
constexpr std::size_t kMaxOutput = 1 << 20;
// Refusals printed by the master before it only counts them (the client sees every one).
constexpr std::uint64_t kPrintedRefusals = 10;

std::string errno_text() { return std::strerror(errno); }
}  // namespace

StreamServer::StreamServer(const StreamOptions& o) : o_(o) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (o_.socket.empty() || o_.socket.size() >= sizeof(addr.sun_path))
        throw std::runtime_error("--trajectory stream:" + o_.socket + ": the socket path must have 1.." +
                                 std::to_string(sizeof(addr.sun_path) - 1) + " characters");
    std::memcpy(addr.sun_path, o_.socket.c_str(), o_.socket.size() + 1);
    struct stat st {};
    if (::lstat(o_.socket.c_str(), &st) == 0) {
        if (!S_ISSOCK(st.st_mode))
            throw std::runtime_error("--trajectory stream:" + o_.socket + ": exists and is not a socket");
        ::unlink(o_.socket.c_str());  // left by an earlier run
    }
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd_ < 0) throw std::runtime_error("stream socket: " + errno_text());
    if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(listen_fd_, 4) != 0) {
        const std::string why = errno_text();
        ::close(listen_fd_);
        throw std::runtime_error("--trajectory stream:" + o_.socket + ": " + why);
    }
    thread_ = std::thread([this] { run(); });
}

StreamServer::~StreamServer() { stop(); }

void StreamServer::stop() {
    if (thread_.joinable()) {
        stop_.store(true, std::memory_order_relaxed);
        thread_.join();
    }
    if (client_) {
        drain_notices();
        flush(*client_);
        ::close(client_->fd);
        client_.reset();
    }
    if (listen_fd_ >= 0) {
        ::close(listen_fd_);
        ::unlink(o_.socket.c_str());
        listen_fd_ = -1;
    }
}

void StreamServer::configure(double rate_hz, std::vector<StreamJointLimits> limits) {
    std::lock_guard lock(mutex_);
    rate_hz_ = rate_hz;
    limits_ = std::move(limits);
    configured_ = true;
}

StreamServerCounters StreamServer::counters() const {
    std::lock_guard lock(mutex_);
    StreamServerCounters c = counters_;
    c.notices_dropped = out_.dropped();
    return c;
}

std::string StreamServer::last_refusal() const {
    std::lock_guard lock(mutex_);
    return last_refusal_;
}

void StreamServer::run() {
    while (!stop_.load(std::memory_order_relaxed)) {
        pollfd p[2] = {{listen_fd_, POLLIN, 0}, {-1, 0, 0}};
        if (client_) p[1] = {client_->fd, static_cast<short>(POLLIN | (client_->out.empty() ? 0 : POLLOUT)), 0};
        // 5 ms: the cycle's replies wait at most this long in their ring.
        ::poll(p, client_ ? 2 : 1, 5);
        if (p[0].revents & POLLIN) accept_client();
        drain_notices();
        if (!client_) continue;
        Client& c = *client_;
        if (p[1].revents & (POLLIN | POLLHUP | POLLERR)) {
            char buf[8192];
            for (;;) {
                const ssize_t r = ::recv(c.fd, buf, sizeof buf, 0);
                if (r > 0) {
                    c.in.append(buf, static_cast<std::size_t>(r));
                    continue;
                }
                if (r == 0 || (errno != EAGAIN && errno != EINTR)) {
                    drop_client(r == 0 ? "the client closed the connection" : "read: " + errno_text());
                    break;
                }
                break;
            }
            if (!client_) continue;
            std::size_t from = 0;
            for (std::size_t nl; client_ && !c.closing && (nl = c.in.find('\n', from)) != std::string::npos; from = nl + 1)
                handle_line(c, std::string_view(c.in).substr(from, nl - from));
            if (!client_) continue;
            c.in.erase(0, from);
            if (c.in.size() > kMaxStreamLine) {
                c.out += "ERROR line longer than " + std::to_string(kMaxStreamLine) + " bytes\n";
                c.closing = true;
                c.in.clear();
            }
        }
        if (client_ && c.hello && !c.answered) {
            std::lock_guard lock(mutex_);
            if (configured_) {
                c.out += format_hello_reply(limits_.size(), rate_hz_, o_);
                for (std::size_t k = 0; k < limits_.size(); ++k) c.out += format_limit(k + 1, limits_[k]);
                if (have_state_) c.out += format_notice(last_state_);
                c.validator.emplace(limits_);
                c.answered = true;
            }
        }
        if (client_ && !flush(c)) continue;
        if (client_ && c.closing && c.out.empty()) drop_client("closed by the master");
    }
}

void StreamServer::accept_client() {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    if (client_) {  // one stream at a time: the arm follows one source
        static constexpr char kBusy[] = "ERROR busy: another client is streaming to this master\n";
        (void)!::send(fd, kBusy, sizeof kBusy - 1, MSG_NOSIGNAL);
        ::close(fd);
        return;
    }
    client_ = std::make_unique<Client>();
    client_->fd = fd;
    client_->id = next_client_++;
    {
        std::lock_guard lock(mutex_);
        ++counters_.connections;
    }
    spdlog::info("stream: client {} connected on {}", client_->id, o_.socket);
}

void StreamServer::drop_client(const std::string& why) {
    if (!client_) return;
    spdlog::info("stream: client {} gone ({})", client_->id, why);
    ::close(client_->fd);
    client_.reset();
}

bool StreamServer::flush(Client& c) {
    while (!c.out.empty()) {
        const ssize_t w = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w > 0) {
            c.out.erase(0, static_cast<std::size_t>(w));
            continue;
        }
        if (w < 0 && (errno == EAGAIN || errno == EINTR)) break;
        drop_client("write: " + errno_text());
        return false;
    }
    if (c.out.size() > kMaxOutput) {
        drop_client("it reads none of the master's replies");
        return false;
    }
    return true;
}

void StreamServer::refuse(Client& c, std::uint64_t seq, bool has_seq, const std::string& why) {
    c.out += has_seq ? "REJECT " + std::to_string(seq) + " " + why + "\n" : "REJECT - " + why + "\n";
    std::uint64_t refused = 0;
    {
        std::lock_guard lock(mutex_);
        refused = ++counters_.refused;
        last_refusal_ = why;
    }
    if (refused <= kPrintedRefusals) spdlog::warn("stream: set-point {} refused: {}", has_seq ? std::to_string(seq) : "-", why);
}

void StreamServer::handle_line(Client& c, std::string_view line) {
    if (!c.hello) {
        const HelloResult h = parse_hello(line);
        if (h.version == 0) {
            c.out += "ERROR " + h.error + "\n";
            c.closing = true;
            return;
        }
        c.hello = true;
        return;
    }
    if (!line.empty() && line.find_first_not_of(" \t\r") == std::string_view::npos) return;  // blank
    if (!c.answered || !c.validator) {
        c.out += "ERROR the first line must be the hello, then wait for the master's reply before set-points\n";
        c.closing = true;
        return;
    }
    ParsedLine p = parse_line(line, c.validator->joints());
    if (p.kind == LineKind::bye) {
        c.closing = true;
        return;
    }
    {
        std::lock_guard lock(mutex_);
        if (p.kind == LineKind::setpoint || p.has_seq) ++counters_.received;
    }
    if (p.kind == LineKind::error) {
        refuse(c, p.setpoint.seq, p.has_seq, p.error);
        return;
    }
    if (auto why = c.validator->check(p.setpoint)) {
        refuse(c, p.setpoint.seq, true, *why);
        return;
    }
    p.setpoint.client = c.id;
    if (!in_.push(p.setpoint)) {
        {
            std::lock_guard lock(mutex_);
            ++counters_.ring_full;
        }
        refuse(c, p.setpoint.seq, true, "overrun: more set-points than the control cycle takes (one per period)");
    }
}

void StreamServer::drain_notices() {
    StreamNotice n;
    while (out_.pop(n)) {
        if (n.kind == StreamNoticeKind::state) {
            last_state_ = n;
            have_state_ = true;
            if (n.mode != said_mode_) {
                if (n.mode == StreamMode::holding)
                    spdlog::warn("stream: no set-point for {} s: the arm decelerates to rest and holds", o_.timeout_s);
                else if (said_mode_ == StreamMode::holding && n.mode == StreamMode::streaming)
                    spdlog::info("stream: set-points again, the arm follows the stream");
                said_mode_ = n.mode;
            }
            if (client_ && client_->answered) client_->out += format_notice(n);
            continue;
        }
        if (n.kind == StreamNoticeKind::reject) {
            std::uint64_t refused = 0;
            {
                std::lock_guard lock(mutex_);
                refused = ++counters_.refused;
                last_refusal_ = n.reason.str();
            }
            if (refused <= kPrintedRefusals) spdlog::warn("stream: set-point {} refused: {}", n.seq, n.reason.view());
        }
        if (client_ && client_->id == n.client) client_->out += format_notice(n);
    }
}

}  // namespace vdc::master
