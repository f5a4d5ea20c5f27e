// vdc_stream_client: stream joint set-points to `vdc-master --trajectory stream:SOCKET`
// (docs/streaming.md). One connection, blocking writes, replies read when asked (poll()).
//
//     vdc::stream::StreamClient c("/run/vdc/stream.sock", std::chrono::seconds(10));
//     const auto pose = c.wait_for_pose(std::chrono::seconds(10));  // where the arm is
//     c.send(t, targets);   // every period of your own loop; t in seconds, increasing
//     c.poll();             // read ACK/SKIP/REJECT and STATE lines; take_replies(), state()
#pragma once
#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace vdc::stream {

struct JointTarget {
    double q = 0.0;    // rad
    double qd = 0.0;   // rad/s
    double qdd = 0.0;  // rad/s²
};

struct JointLimit {
    double position_min = 0.0, position_max = 0.0, velocity = 0.0, acceleration = 0.0;
};

// The master's answer to the hello: the arm and the stream's rules.
struct ServerInfo {
    int version = 0;
    std::size_t joints = 0;
    double rate_hz = 0.0;
    double timeout_s = 0.0;
    double max_step = 0.0;           // rad
    double max_velocity_step = 0.0;  // rad/s
    double max_acceleration = 0.0;   // rad/s²
    std::vector<JointLimit> limits;  // one per joint
};

// STATE: starting | waiting | streaming | holding | held, the master's trajectory time, and
// the desired position (empty while starting).
struct ArmState {
    std::string mode;
    double t_s = 0.0;
    std::vector<double> q;
};

struct Reply {
    enum Kind { ack, skip, reject } kind = ack;
    std::uint64_t seq = 0;  // 0 for a REJECT of a line whose seq could not be read
    std::string reason;     // reject
};

class StreamError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class StreamClient {
public:
    // Connects to `path` (retrying while nothing listens there, for up to `wait`), says hello
    // and reads the master's reply and limits; the master answers once the arm is assembled,
    // so this waits for that too (up to `wait`, at least 1 s). Throws StreamError.
    explicit StreamClient(const std::string& path, std::chrono::milliseconds wait = std::chrono::milliseconds(0));
    ~StreamClient();
    StreamClient(const StreamClient&) = delete;
    StreamClient& operator=(const StreamClient&) = delete;

    const ServerInfo& info() const noexcept { return info_; }
    // Reads what the master sent: waits up to `timeout` for something, then takes all there is.
    // False once the master has closed the connection (an ERROR line is in error()).
    bool poll(std::chrono::milliseconds timeout = std::chrono::milliseconds(0));
    // Polls until a STATE with a pose arrives. Throws StreamError on timeout or close.
    ArmState wait_for_pose(std::chrono::milliseconds timeout);
    const std::optional<ArmState>& state() const noexcept { return state_; }
    // Sends one set-point for every joint (targets.size() == info().joints), stamped t_s.
    // Returns its sequence number (1, 2, ...). Throws StreamError if the master is gone.
    std::uint64_t send(double t_s, std::span<const JointTarget> targets);
    // The replies read so far, oldest first; they are handed over once.
    std::vector<Reply> take_replies();
    const std::string& error() const noexcept { return error_; }
    // BYE and close (the destructor does it too).
    void close() noexcept;

private:
    bool read_some(int timeout_ms);
    void handle(const std::string& line);

    int fd_ = -1;
    bool open_ = false;
    ServerInfo info_;
    std::string in_;
    std::optional<ArmState> state_;
    std::vector<Reply> replies_;
    std::string error_;
    std::uint64_t seq_ = 0;
};

}  // namespace vdc::stream
