// A master's cycle for daemon tests: A_REQUEST then D (torque mode) to modules first..first+n-1
// every period, from a SCHED_FIFO thread with absolute sleeps, on a Bus of its own (another
// socket on the same interface leaves management to the test's Bus). What a real master does
// between the test's checks, so the daemon runs at its shipped watchdog (50 periods) and a
// test that pauses for management does not trip it. Needs root (SCHED_FIFO, AF_PACKET).
#pragma once
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::test {

class CycleDriver {
public:
    // Starts at cycle `first_cycle`; `torques` has one value per module.
    CycleDriver(const drv::EthConfig& ec, std::uint16_t session, std::uint8_t first, std::vector<CommD> torques,
                std::uint32_t first_cycle, std::int64_t period_ns = 1'000'000)
        : bus_(ec), session_(session), first_(first), torques_(std::move(torques)), cycle_(first_cycle),
          period_ns_(period_ns) {
        thread_ = std::thread([this] { run(); });
    }
    ~CycleDriver() { stop(); }
    CycleDriver(const CycleDriver&) = delete;
    CycleDriver& operator=(const CycleDriver&) = delete;

    // Ends the cycles; returns the next cycle number (for a test that goes on by hand).
    std::uint32_t stop() {
        stop_.store(true);
        if (thread_.joinable()) thread_.join();
        return cycle_;
    }
    std::uint64_t cycles() const { return cycles_.load(); }
    std::uint64_t answered() const { return answered_.load(); }  // cycles whose every A was answered
    bool realtime() const { return fifo_.load(); }

private:
    void run() {
        rt::RealtimeSettings s;
        s.lock_memory = false;  // the test process; the daemon under test locks its own
        s.priority = 80;
        fifo_.store(rt::apply_realtime(s).fifo);
        const drv::MacAddress group = proto::ProtocolConfig{}.group_mac;
        const auto n = static_cast<std::uint8_t>(torques_.size());
        std::int64_t next = rt::now_ns();
        while (!stop_.load()) {
            bus_.send(group, proto::encode_a_request(bus_.tx, bus_.cfg, {cycle_, session_, 2, {}}, first_, n));
            int replies = 0;
            const drv::MonoNs a_deadline = next + period_ns_ / 2;
            drv::Received r;
            while (replies < n && bus_.eth.receive(bus_.rx, a_deadline, r) == drv::Status::ok) {
                const auto m = proto::decode_message({bus_.rx.data(), r.length});
                if (m.ok() && m.value.header.type == proto::MsgType::a_reply && m.value.header.cycle == cycle_) ++replies;
            }
            bus_.send(group, proto::encode_d(bus_.tx, bus_.cfg, {cycle_, session_, 2, {}}, first_,
                                             std::span<const CommD>(torques_.data(), torques_.size())));
            if (replies == n) ++answered_;
            ++cycles_;
            ++cycle_;
            next += period_ns_;
            rt::sleep_until_ns(next);
        }
    }

    Bus bus_;
    std::uint16_t session_;
    std::uint8_t first_;
    std::vector<CommD> torques_;
    std::uint32_t cycle_;
    std::int64_t period_ns_;
    std::atomic<bool> stop_{false}, fifo_{false};
    std::atomic<std::uint64_t> cycles_{0}, answered_{0};
    std::thread thread_;
};

}  // namespace vdc::test
