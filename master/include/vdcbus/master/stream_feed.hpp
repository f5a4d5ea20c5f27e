// The edge between the stream's socket thread and the control cycle (docs/streaming.md): once
// per control period, before the cycle's wake-up, vdc-master's loop takes the set-points
// queued since the last one, keeps the newest (the others are answered SKIP), lets the
// trajectory's StreamFollower take or refuse it, and sends back the replies and, every
// kStateEvery cycles and at each change, the arm's state. Real-time thread; allocates nothing.
#pragma once
#include <array>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "vdcbus/master/master_node.hpp"
#include "vdcbus/master/stream_server.hpp"

namespace vdc::master {

// 20 ms at 1 kHz: a client learns the pose (and a hold) within that.
constexpr std::uint32_t kStateEvery = 20;

struct StreamFeedCounters {
    std::uint64_t taken = 0;       // ACK: used by a cycle
    std::uint64_t skipped = 0;     // SKIP: a newer one came in the same period
    std::uint64_t rejected = 0;    // REJECT by the cycle (step, stale, arm not running)
    std::uint64_t timeouts = 0;    // streaming → holding
};

class StreamFeed {
public:
    explicit StreamFeed(StreamServer& server) noexcept : server_(server) {}
    // Before the cycle that wakes at wake_ns.
    void before_cycle(const MasterNode& node, MasterRuntime& m, std::int64_t wake_ns) noexcept;
    const StreamFeedCounters& counters() const noexcept { return c_; }
    StreamMode mode() const noexcept { return mode_; }

private:
    void reply(StreamNoticeKind kind, const StreamSetpoint& sp, std::string_view why = {}) noexcept;

    StreamServer& server_;
    std::array<StreamSetpoint, 2> buf_{};
    StreamNotice notice_;
    StreamFeedCounters c_;
    StreamMode mode_ = StreamMode::starting;
    std::uint32_t since_state_ = 0;
};

// Rate limit: pops every set-point `pop(StreamSetpoint&)` yields into `buf` (alternately) and
// returns the index of the newest, or -1 if none came; `skip(const StreamSetpoint&)` is called
// for each older one. At most one set-point per control period reaches the follower.
template <class Pop, class Skip>
int pop_newest(std::array<StreamSetpoint, 2>& buf, Pop&& pop, Skip&& skip) noexcept {
    int newest = -1;
    for (int i = 0; pop(buf[static_cast<std::size_t>(i)]); i ^= 1) {
        if (newest >= 0) skip(buf[static_cast<std::size_t>(newest)]);
        newest = i;
    }
    return newest;
}

// The JSON summary's "stream" object (docs/streaming.md).
nlohmann::ordered_json stream_summary(const StreamServer& server, const StreamFeed& feed);

}  // namespace vdc::master
