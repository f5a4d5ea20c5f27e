// The socket side of --trajectory stream:SOCKET (docs/streaming.md): a non-real-time thread
// that serves one client at a time on a Unix-domain socket, parses and checks its set-points
// (stream_protocol.hpp, stream_check.hpp) and hands those that pass to the control cycle
// through a lock-free ring; the cycle's replies and the arm's state come back through another
// and are written to the client. The real-time thread only calls pop_setpoint() and notify().
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "vdcbus/master/stream_setpoint.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace vdc::master {

struct StreamServerCounters {
    std::uint64_t connections = 0;
    std::uint64_t received = 0;         // SP lines read
    std::uint64_t refused = 0;          // REJECTs sent: by the checks here or by the control cycle
    std::uint64_t ring_full = 0;        // passed, but the ring to the cycle was full (refused too)
    std::uint64_t notices_dropped = 0;  // replies the cycle could not queue (the thread fell behind)
};

class StreamServer {
public:
    // Binds and listens at o.socket (a socket file left by an earlier run is replaced; any
    // other file there is an error) and starts the thread. Throws std::runtime_error naming
    // the path.
    explicit StreamServer(const StreamOptions& o);
    ~StreamServer();
    StreamServer(const StreamServer&) = delete;
    StreamServer& operator=(const StreamServer&) = delete;

    // The assembled arm: its rate and every joint's limits. A client's hello is answered from then on.
    void configure(double rate_hz, std::vector<StreamJointLimits> limits);
    // Real-time side: lock-free, allocation-free.
    bool pop_setpoint(StreamSetpoint& sp) noexcept { return in_.pop(sp); }
    void notify(const StreamNotice& n) noexcept { out_.push(n); }

    // Stops the thread (what the cycle said is written to the client first) and closes.
    void stop();
    StreamServerCounters counters() const;
    std::string last_refusal() const;  // the last reason sent in a REJECT ("" if none)
    const std::string& path() const noexcept { return o_.socket; }

private:
    struct Client;
    void run();
    void accept_client();
    void handle_line(Client& c, std::string_view line);
    void drain_notices();
    void refuse(Client& c, std::uint64_t seq, bool has_seq, const std::string& why);
    bool flush(Client& c);
    void drop_client(const std::string& why);

    StreamOptions o_;
    int listen_fd_ = -1;
    rt::SpscRing<StreamSetpoint> in_{256};  // 256 ms at 1 kHz of set-points the cycle has not taken
    rt::SpscRing<StreamNotice> out_{2048};
    std::unique_ptr<Client> client_;
    std::uint32_t next_client_ = 1;
    mutable std::mutex mutex_;  // configure(), counters, last refusal: never the real-time thread
    bool configured_ = false;
    double rate_hz_ = 0.0;
    std::vector<StreamJointLimits> limits_;
    StreamServerCounters counters_;
    std::string last_refusal_;
    StreamNotice last_state_;  // sent to a new client after its hello
    bool have_state_ = false;
    StreamMode said_mode_ = StreamMode::starting;  // the last mode printed
    std::uint64_t refusals_printed_ = 0;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

}  // namespace vdc::master
