#include "vdcbus/drivers/loopback.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace vdc::drv {

namespace {
std::int64_t realtime_now() noexcept {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
// libstdc++'s steady_clock is CLOCK_MONOTONIC, so an absolute MonoNs maps 1:1 onto it and
// wait_until uses pthread_cond_clockwait(CLOCK_MONOTONIC).
std::chrono::steady_clock::time_point to_steady(MonoNs t) {
    return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t));
}
}  // namespace

LoopbackEndpoint::LoopbackEndpoint(LoopbackBus& bus, std::size_t index, MacAddress mac, const LoopbackConfig& cfg)
    : bus_(bus), index_(index), mac_(mac), group_(cfg.group), max_payload_(cfg.max_payload), ring_(cfg.queue_capacity) {
    for (auto& s : ring_) s.data.resize(max_payload_);
}

bool LoopbackEndpoint::is_ours(const MacAddress& dst) const noexcept {
    return dst == mac_ || dst == kBroadcastMac || dst == group_;
}

Status LoopbackEndpoint::send(const Address& destination, std::span<const std::uint8_t> payload) noexcept {
    if (payload.size() > max_payload_) {
        std::lock_guard lk(mu_);
        ++c_.send_errors;
        return Status::too_large;
    }
    bus_.deliver(index_, mac_, destination.mac, payload);
    std::lock_guard lk(mu_);
    ++c_.sent;
    return Status::ok;
}

void LoopbackEndpoint::enqueue(const MacAddress& src, const MacAddress& dst,
                               std::span<const std::uint8_t> payload) noexcept {
    {
        std::lock_guard lk(mu_);
        if (count_ == ring_.size()) {
            ++overflows_;
            return;
        }
        Slot& s = ring_[(head_ + count_) % ring_.size()];
        std::memcpy(s.data.data(), payload.data(), payload.size());
        s.length = payload.size();
        s.src = src;
        s.dst = dst;
        s.realtime_ns = realtime_now();
        s.mono_ns = rt::now_ns();
        ++count_;
    }
    cv_.notify_one();
}

Status LoopbackEndpoint::receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept {
    return take(buffer, deadline, true, out);
}

Status LoopbackEndpoint::try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept {
    return take(buffer, 0, false, out);
}

Status LoopbackEndpoint::take(std::span<std::uint8_t> buffer, MonoNs deadline, bool count_timeout,
                              Received& out) noexcept {
    std::unique_lock lk(mu_);
    for (;;) {
        while (count_ == 0) {
            if (rt::now_ns() >= deadline) {
                if (count_timeout) ++c_.timed_out;
                return Status::timed_out;
            }
            cv_.wait_until(lk, to_steady(deadline));
        }
        Slot& s = ring_[head_];
        head_ = (head_ + 1) % ring_.size();
        --count_;
        if (!is_ours(s.dst)) {
            ++c_.filtered;
            continue;
        }
        const std::size_t n = std::min(s.length, buffer.size());
        std::memcpy(buffer.data(), s.data.data(), n);
        out.length = n;
        out.wire_length = s.length;
        out.kernel_realtime_ns = s.realtime_ns;
        out.kernel_monotonic_ns = s.mono_ns;
        out.source = Address{s.src, 0};
        out.destination = Address{s.dst, 0};
        if (n < s.length) {
            ++c_.truncated;
            return Status::truncated;
        }
        ++c_.received;
        return Status::ok;
    }
}

std::size_t LoopbackEndpoint::drain() noexcept {
    std::lock_guard lk(mu_);
    const std::size_t n = count_;
    head_ = (head_ + count_) % ring_.size();
    count_ = 0;
    c_.drained += n;
    return n;
}

Counters LoopbackEndpoint::counters() noexcept {
    std::lock_guard lk(mu_);
    Counters c = c_;
    c.rx_queue_overflows = overflows_;
    return c;
}

LoopbackBus::LoopbackBus(const LoopbackConfig& cfg) : cfg_(cfg) {
    if (cfg.modules == 0 || cfg.modules > 254)
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "LoopbackConfig.modules = " + std::to_string(cfg.modules) + ": allowed 1..254");
    if (cfg.queue_capacity == 0)
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "LoopbackConfig.queue_capacity = 0: allowed >= 1");
    if (is_group(cfg.base_mac) || !is_group(cfg.group))
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "LoopbackConfig: base_mac must be unicast and group must be a group address");
    for (std::size_t i = 0; i <= cfg.modules; ++i) {
        MacAddress mac = cfg.base_mac;
        mac[5] = static_cast<std::uint8_t>(mac[5] + i);
        endpoints_.push_back(std::make_unique<LoopbackEndpoint>(*this, i, mac, cfg));
    }
}

LoopbackEndpoint& LoopbackBus::module(std::size_t i) {
    if (i >= module_count())
        throw std::out_of_range("LoopbackBus::module(" + std::to_string(i) + "): bus has " +
                                std::to_string(module_count()) + " modules");
    return *endpoints_[i + 1];
}

void LoopbackBus::deliver(std::size_t from, const MacAddress& src, const MacAddress& dst,
                          std::span<const std::uint8_t> payload) noexcept {
    if (from == 0) {
        for (std::size_t i = 1; i < endpoints_.size(); ++i) endpoints_[i]->enqueue(src, dst, payload);
    } else {
        endpoints_[0]->enqueue(src, dst, payload);
    }
}

}  // namespace vdc::drv
