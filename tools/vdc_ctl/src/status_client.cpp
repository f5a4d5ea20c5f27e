#include "status_client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "vdcbus/rt/clock.hpp"

namespace vdc::ctl {

nlohmann::ordered_json query_master_status(const std::string& socket_path, int timeout_ms) {
    sockaddr_un a{};
    if (socket_path.empty() || socket_path.size() >= sizeof a.sun_path)
        throw std::runtime_error("status socket '" + socket_path + "': the path must be 1-" +
                                 std::to_string(sizeof a.sun_path - 1) + " characters");
    a.sun_family = AF_UNIX;
    std::memcpy(a.sun_path, socket_path.c_str(), socket_path.size());
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) throw std::runtime_error(std::string("socket(AF_UNIX): ") + std::strerror(errno));
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
        throw std::runtime_error("status socket '" + socket_path + "': " + std::strerror(errno) +
                                 " (is vdc-master running with --status-socket " + socket_path + "?)");
    const char request[] = "status\n";
    if (::send(fd, request, sizeof request - 1, MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof request - 1))
        throw std::runtime_error("status socket '" + socket_path + "': send: " + std::strerror(errno));
    std::string answer;
    const std::int64_t deadline = rt::now_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    char buf[4096];
    for (;;) {
        const std::int64_t left_ms = (deadline - rt::now_ns()) / 1'000'000;
        if (left_ms <= 0) throw std::runtime_error("status socket '" + socket_path + "': no answer within " +
                                                   std::to_string(timeout_ms) + " ms");
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, static_cast<int>(left_ms)) <= 0) continue;
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw std::runtime_error("status socket '" + socket_path + "': recv: " + std::strerror(errno));
        }
        if (n == 0) break;
        answer.append(buf, static_cast<std::size_t>(n));
        if (answer.size() > (1u << 20)) throw std::runtime_error("status socket '" + socket_path + "': answer over 1 MiB");
    }
    try {
        return nlohmann::ordered_json::parse(answer);
    } catch (const nlohmann::json::exception& e) {
        throw std::runtime_error("status socket '" + socket_path + "': the answer is not JSON: " + e.what());
    }
}

std::string status_text(const nlohmann::ordered_json& s) {
    auto num = [&](const nlohmann::ordered_json& j, const char* k) -> std::string {
        if (!j.contains(k) || j[k].is_null()) return "-";
        if (j[k].is_number_float()) {
            char b[32];
            std::snprintf(b, sizeof b, "%.0f", j[k].get<double>());
            return b;
        }
        return j[k].dump();
    };
    std::string t;
    t += "master: " + s.value("phase", std::string("?")) + ", cycle " + num(s, "cycle") + ", " +
         num(s, "cycles_logged") + " cycles logged, missed " + num(s, "missed_deadlines") + ", held " +
         (s.value("held", false) ? "yes" : "no") + "\n";
    if (s.contains("comm_us"))
        t += "comm p50/p99/max " + num(s["comm_us"], "p50") + "/" + num(s["comm_us"], "p99") + "/" +
             num(s["comm_us"], "max") + " us, lost replies " + num(s, "lost_replies") + "\n";
    if (s.contains("modules"))
        for (const auto& m : s["modules"])
            t += "  " + m.value("name", std::string("?")) + " (" + m.value("station", std::string("?")) +
                 "): " + m.value("state", std::string("?")) + ", lost " + num(m, "lost_replies") +
                 (m.contains("faults") && m["faults"] != "none" ? ", faults " + m["faults"].get<std::string>() : "") +
                 "\n";
    return t;
}

}  // namespace vdc::ctl
