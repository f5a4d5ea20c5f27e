// In-process loopback bus: one master endpoint and N module endpoints behind the Transport
// interface, so the master/daemon logic can be unit-tested without root or a kernel network.
//
// Semantics mirror a switched raw-Ethernet bus (a Linux bridge, see tests/drivers):
//   master sends     -> a copy is queued at every module (the bridge floods group frames);
//   a module sends   -> queued at the master only (a bridge forwards unicast to one port);
//   each endpoint keeps frames addressed to its own MAC, the bus group or broadcast and counts
//   the rest as `filtered`, exactly as EthTransport does.
// A full receive queue drops the new frame and counts it in rx_queue_overflows (like the
// kernel's socket queue).
//
// Test-only transport: each endpoint's queue is a fixed-capacity ring of preallocated slots
// (no allocation after construction) behind a std::mutex, with a condition variable for the
// receive deadline. The mutex is fine for unit tests and vdc-dynamics; it is not what an RT
// loop against real hardware uses (EthTransport/CanTransport take no user-space locks).
#pragma once
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "vdcbus/drivers/transport.hpp"

namespace vdc::drv {

struct LoopbackConfig {
    std::size_t modules = 1;          // module endpoints (1 = a plain pair)
    std::size_t queue_capacity = 64;  // frames each endpoint can hold before dropping
    std::size_t max_payload = 1500;   // like an Ethernet MTU
    // Locally administered unicast base: master = base, module i = base with last octet i+1.
    MacAddress base_mac{0x02, 0x76, 0x64, 0x63, 0x00, 0x00};
    MacAddress group{0x01, 0x76, 0x64, 0x63, 0x00, 0x01};  // the bus multicast group
};

class LoopbackBus;

class LoopbackEndpoint final : public Transport {
public:
    LoopbackEndpoint(LoopbackBus& bus, std::size_t index, MacAddress mac, const LoopbackConfig& cfg);

    Status send(const Address& destination, std::span<const std::uint8_t> payload) noexcept override;
    Status receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept override;
    Status try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept override;
    std::size_t drain() noexcept override;
    Counters counters() noexcept override;
    std::size_t max_payload() const noexcept override { return max_payload_; }
    Address local_address() const noexcept override { return Address{mac_, 0}; }
    int last_errno() const noexcept override { return 0; }

    // Called by the bus with the sender's data (copies into a preallocated slot).
    void enqueue(const MacAddress& src, const MacAddress& dst, std::span<const std::uint8_t> payload) noexcept;

private:
    struct Slot {
        std::vector<std::uint8_t> data;  // sized max_payload at construction, never resized
        std::size_t length = 0;
        MacAddress src{}, dst{};
        std::int64_t realtime_ns = 0;
        MonoNs mono_ns = 0;
    };
    bool is_ours(const MacAddress& dst) const noexcept;
    Status take(std::span<std::uint8_t> buffer, MonoNs deadline, bool count_timeout, Received& out) noexcept;

    LoopbackBus& bus_;
    std::size_t index_;  // 0 = master, i+1 = module i
    MacAddress mac_;
    MacAddress group_;
    std::size_t max_payload_;

    std::mutex mu_;
    std::condition_variable cv_;
    std::vector<Slot> ring_;
    std::size_t head_ = 0, count_ = 0;
    Counters c_{};  // rx-side fields guarded by mu_; tx-side fields touched only by the owner
    std::uint64_t overflows_ = 0;  // guarded by mu_
};

class LoopbackBus {
public:
    explicit LoopbackBus(const LoopbackConfig& cfg = {});
    LoopbackBus(const LoopbackBus&) = delete;
    LoopbackBus& operator=(const LoopbackBus&) = delete;

    LoopbackEndpoint& master() noexcept { return *endpoints_[0]; }
    LoopbackEndpoint& module(std::size_t i);
    std::size_t module_count() const noexcept { return endpoints_.size() - 1; }
    const MacAddress& group() const noexcept { return cfg_.group; }

private:
    friend class LoopbackEndpoint;
    void deliver(std::size_t from, const MacAddress& src, const MacAddress& dst,
                 std::span<const std::uint8_t> payload) noexcept;

    LoopbackConfig cfg_;
    std::vector<std::unique_ptr<LoopbackEndpoint>> endpoints_;
};

}  // namespace vdc::drv
