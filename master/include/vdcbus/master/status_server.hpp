// The live status of a running master (docs/master.md, "Live status"): a Unix-domain stream
// socket, served by a thread of its own, that answers "status\n" with one JSON object and closes.
// It reads only what the logger thread already has (LogWriter::live_status) and an atomic phase:
// the real-time thread is never asked for anything, so a query cannot change its timing.
#pragma once
#include <atomic>
#include <functional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

namespace vdc::master {

class StatusServer {
public:
    // Binds `path` (mode 0660; a stale socket file nobody answers on is replaced, a live one is
    // refused: another master runs). Throws std::runtime_error naming the path and the reason.
    // `status()` is called on the server's thread for every query.
    StatusServer(std::string path, std::function<nlohmann::ordered_json()> status);
    ~StatusServer();  // stops the thread, removes the socket file
    StatusServer(const StatusServer&) = delete;
    StatusServer& operator=(const StatusServer&) = delete;

    const std::string& path() const noexcept { return path_; }
    std::uint64_t queries() const noexcept { return queries_.load(std::memory_order_relaxed); }

private:
    void run();
    void serve(int client);

    std::string path_;
    std::function<nlohmann::ordered_json()> status_;
    int listen_fd_ = -1;
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> queries_{0};
    std::thread thread_;
};

}  // namespace vdc::master
