#include "vdcbus/master/status_server.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "vdcbus/rt/clock.hpp"

namespace vdc::master {
namespace {

sockaddr_un address_of(const std::string& path) {
    sockaddr_un a{};
    if (path.empty() || path.size() >= sizeof a.sun_path)
        throw std::runtime_error("--status-socket '" + path + "': the path must be 1-" +
                                 std::to_string(sizeof a.sun_path - 1) + " characters");
    a.sun_family = AF_UNIX;
    std::memcpy(a.sun_path, path.c_str(), path.size());
    return a;
}

// Somebody answers on it: another master (or anything else) uses the path.
bool in_use(const sockaddr_un& a) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return false;
    const bool live = ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return live;
}

}  // namespace

StatusServer::StatusServer(std::string path, std::function<nlohmann::ordered_json()> status)
    : path_(std::move(path)), status_(std::move(status)) {
    const sockaddr_un a = address_of(path_);
    struct stat st {};
    if (::lstat(path_.c_str(), &st) == 0) {
        if (!S_ISSOCK(st.st_mode))
            throw std::runtime_error("--status-socket '" + path_ + "': exists and is not a socket (not replaced)");
        if (in_use(a)) throw std::runtime_error("--status-socket '" + path_ + "': another program answers on it");
        ::unlink(path_.c_str());  // left by a master that did not end cleanly
    }
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (listen_fd_ < 0) throw std::runtime_error(std::string("--status-socket: socket: ") + std::strerror(errno));
    if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 8) != 0) {
        const int e = errno;
        ::close(listen_fd_);
        throw std::runtime_error("--status-socket '" + path_ + "': " + std::strerror(e) +
                                 (e == ENOENT ? " (its directory must exist)" : ""));
    }
    ::chmod(path_.c_str(), 0660);  // the owner and its group (operators) may query
    thread_ = std::thread([this] { run(); });
}

StatusServer::~StatusServer() {
    stop_.store(true, std::memory_order_relaxed);
    if (thread_.joinable()) thread_.join();
    if (listen_fd_ >= 0) ::close(listen_fd_);
    ::unlink(path_.c_str());
}

void StatusServer::run() {
    while (!stop_.load(std::memory_order_relaxed)) {
        pollfd p{listen_fd_, POLLIN, 0};
        if (::poll(&p, 1, 100) <= 0) continue;  // 100 ms: how soon the destructor is heard
        const int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
        if (client < 0) continue;
        serve(client);
        ::close(client);
    }
}

// One query per connection: a line ("status"), the answer, close. A client that says nothing
// for a second is dropped (one slow client cannot hold the socket).
void StatusServer::serve(int client) {
    std::string line;
    const std::int64_t deadline = rt::now_ns() + 1'000'000'000;
    char buf[256];
    while (line.find('\n') == std::string::npos && line.size() < 256) {
        const std::int64_t left_ms = (deadline - rt::now_ns()) / 1'000'000;
        if (left_ms <= 0) return;
        pollfd p{client, POLLIN, 0};
        if (::poll(&p, 1, static_cast<int>(left_ms)) <= 0) continue;
        const ssize_t n = ::recv(client, buf, sizeof buf, 0);
        if (n <= 0) break;
        line.append(buf, static_cast<std::size_t>(n));
    }
    const std::string request = line.substr(0, line.find_first_of("\r\n"));
    nlohmann::ordered_json answer;
    if (request == "status") {
        answer = status_();
        queries_.fetch_add(1, std::memory_order_relaxed);
    } else {
        answer = {{"error", "unknown request '" + request.substr(0, 64) + "': the one request is 'status'"}};
    }
    const std::string text = answer.dump(2) + "\n";
    std::size_t sent = 0;
    while (sent < text.size()) {
        const ssize_t n = ::send(client, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
        if (n <= 0) return;
        sent += static_cast<std::size_t>(n);
    }
}

}  // namespace vdc::master
