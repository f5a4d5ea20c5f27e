// The one transport interface every bus driver implements (raw Ethernet, SocketCAN, loopback).
// SOEM style: small and explicit. One owner thread per transport; per-frame calls never
// allocate, never take a blocking lock in the kernel-backed transports, and report errors as
// a Status code. Construction failures throw TransportError with a message saying what to do.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <system_error>

#include "vdcbus/rt/clock.hpp"

namespace vdc::drv {

// Absolute time on CLOCK_MONOTONIC in nanoseconds: deadlines are absolute so a loop that
// retries after a filtered frame never stretches its cycle.
using MonoNs = std::int64_t;

// The clock of every deadline is the project's one clock, rt::now_ns (rt/clock.hpp).

using MacAddress = std::array<std::uint8_t, 6>;
inline constexpr MacAddress kBroadcastMac{0xff, 0xff, 0xff, 0xff, 0xff, 0xff};
// Group bit of the first octet (IEEE 802: multicast and broadcast).
constexpr bool is_group(const MacAddress& m) noexcept { return (m[0] & 0x01) != 0; }
std::string to_string(const MacAddress& m);

// Where a frame goes to / came from. Ethernet-like transports use `mac`. On CAN, `can_id` is
// the frame's identifier in Linux's encoding (11-bit id, or 29-bit id | CAN_EFF_FLAG) for the
// frame transport (CanTransport), and the sender's or receiver's *station* for the message
// transport above it (CanMessageTransport): a module's node id 1-126, kCanNodeAll for every
// module, kCanMasterStation for the master. Either way an Address names one station, so the
// master and the module daemon compare it the same on both buses.
struct Address {
    MacAddress mac{};
    std::uint32_t can_id = 0;
    friend bool operator==(const Address&, const Address&) = default;
};
// The master's station on CAN: it has no node id (each master function is its own
// identifier), so a value outside the 7-bit node range stands for it.
inline constexpr std::uint32_t kCanMasterStation = 0x80;
// A station in words: the MAC on Ethernet, "CAN node 3" or "CAN master" on CAN.
std::string to_string(const Address& a);
// The bytes that name a station in an authentication tag (protocol/auth.hpp): its 6-byte MAC
// on Ethernet, its one station byte on CAN (the node id, or kCanMasterStation).
struct StationBytes {
    std::array<std::uint8_t, 6> bytes{};
    std::size_t size = 0;
    std::span<const std::uint8_t> span() const noexcept { return {bytes.data(), size}; }
};
constexpr StationBytes station_bytes(const Address& a) noexcept {
    if (a.mac != MacAddress{}) return {a.mac, 6};
    return {{static_cast<std::uint8_t>(a.can_id), 0, 0, 0, 0, 0}, 1};
}

// Per-frame outcome.
enum class Status : std::uint8_t {
    ok = 0,
    timed_out,      // receive: the deadline passed with no frame for us
    truncated,      // receive: frame longer than the caller's buffer; the first bytes are kept
    too_large,      // send: payload larger than max_payload()
    tx_queue_full,  // send: kernel/device queue full (ENOBUFS/EAGAIN); retry next cycle
    link_down,      // send/receive: interface down or gone (ENETDOWN/ENXIO/ENODEV)
    io_error,       // any other errno; see last_errno()
};
const char* to_string(Status s) noexcept;

// What receive() learned about the frame it returned.
struct Received {
    std::size_t length = 0;          // payload bytes written to the caller's buffer
    std::size_t wire_length = 0;     // payload bytes the frame had (> length when truncated)
    std::int64_t kernel_realtime_ns = 0;  // SO_TIMESTAMPNS (CLOCK_REALTIME) of arrival
    MonoNs kernel_monotonic_ns = 0;  // the same instant mapped to CLOCK_MONOTONIC
    Address source{};
    Address destination{};
};

// Cumulative since construction. Counters are plain integers owned by the transport's thread.
struct Counters {
    std::uint64_t sent = 0;
    std::uint64_t received = 0;            // frames returned to the caller
    std::uint64_t filtered = 0;            // frames that reached us but were not ours (dropped)
    std::uint64_t timed_out = 0;           // receive() calls that hit their deadline
    std::uint64_t rx_queue_overflows = 0;  // frames the kernel dropped: our queue was full
    std::uint64_t send_errors = 0;         // send() calls that did not return ok
    std::uint64_t truncated = 0;           // frames longer than the caller's buffer
    std::uint64_t drained = 0;             // frames discarded by drain()
};

// How receive() waits for a frame: sleep in the kernel until one arrives or the deadline
// passes (the default), or poll without sleeping (receive_until below), which saves a
// wake-up per frame and occupies the CPU: for a pinned thread during short reply windows.
enum class WaitMode : std::uint8_t { sleep, spin };

class Transport {
public:
    virtual ~Transport() = default;
    Transport() = default;
    Transport(const Transport&) = delete;
    Transport& operator=(const Transport&) = delete;

    // Send one frame of `payload` to `destination` (the transport adds its own header).
    virtual Status send(const Address& destination, std::span<const std::uint8_t> payload) noexcept = 0;
    // Wait until `deadline` (absolute CLOCK_MONOTONIC ns) for one frame addressed to us and
    // copy its payload into `buffer`. Frames not for us are counted as filtered and skipped.
    virtual Status receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept = 0;
    // One frame if one is queued, without waiting: ok (or truncated) with `out` filled, or
    // timed_out when nothing is queued (not counted in Counters::timed_out: nothing was awaited).
    // For a thread that waits on many transports at once (WaitSet) and then reads each.
    virtual Status try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept = 0;
    // The descriptor that becomes readable when a frame is queued (for a WaitSet); -1 when the
    // transport has none (the in-process loopback).
    virtual int wait_fd() const noexcept { return -1; }
    // Discard everything queued; returns how many frames were dropped.
    virtual std::size_t drain() noexcept = 0;
    // Snapshot of the counters (kernel-backed transports fold in the kernel drop count).
    virtual Counters counters() noexcept = 0;
    // Largest payload send() accepts.
    virtual std::size_t max_payload() const noexcept = 0;
    virtual Address local_address() const noexcept = 0;
    // errno of the last call that returned io_error/link_down/tx_queue_full (0 if none).
    virtual int last_errno() const noexcept = 0;

    // Kernel-backed transports honour it; the in-process loopback always sleeps.
    void set_wait_mode(WaitMode mode) noexcept { wait_mode_ = mode; }
    WaitMode wait_mode() const noexcept { return wait_mode_; }

protected:
    WaitMode wait_mode_ = WaitMode::sleep;
};

// Why a transport could not be opened. The message names the interface and what to do.
class TransportError : public std::system_error {
public:
    enum class Kind : std::uint8_t {
        no_such_interface,
        not_permitted,
        mtu_too_small,
        not_fd_capable,
        no_socketcan,
        not_a_can_interface,
        invalid_config,
        system,
    };
    TransportError(Kind kind, int err, const std::string& what)
        : std::system_error(err, std::generic_category(), what), kind_(kind) {}
    Kind kind() const noexcept { return kind_; }

private:
    Kind kind_;
};

// Helpers used by the kernel-backed transports to build the messages above (one wording).
[[noreturn]] void throw_no_such_interface(const std::string& ifname);
[[noreturn]] void throw_not_permitted(const std::string& what, int err);
[[noreturn]] void throw_system(const std::string& what, int err);

// Map errno of a send/recv to a Status.
Status status_from_errno(int err) noexcept;

// Wait until `fd` is readable or the absolute deadline passes (ppoll, EINTR retried with the
// remaining time). Returns 1 readable, 0 deadline passed, -errno on error.
int wait_readable(int fd, MonoNs deadline) noexcept;

// What one non-blocking read of a kernel-backed transport found.
enum class RxResult : std::uint8_t { frame, not_ours, empty, error };

// Count a frame handed to the caller: `truncated` if it was longer than the buffer.
inline Status count_received(const Received& out, Counters& c) noexcept {
    if (out.length < out.wire_length) {
        ++c.truncated;
        return Status::truncated;
    }
    ++c.received;
    return Status::ok;
}

// The receive loop every kernel-backed transport shares: take what is queued, skip frames not
// for us, otherwise wait until the absolute deadline: `sleep` waits for `fd` in the kernel,
// `spin` polls recv_one again (SOEM's recv(MSG_DONTWAIT) loop: no wake-up per frame, tens of
// microseconds on a VM whose idle vCPUs halt, but the CPU is busy for the whole wait; for a
// pinned thread that owns its CPU). `recv_one()` reads one frame into `out` and returns an
// RxResult; on `error` it has set `last_errno`.
// The non-waiting half (Transport::try_receive): the first queued frame for us, skipping the
// others; timed_out (not counted) when nothing is queued.
template <class RecvOne>
Status receive_queued(const Received& out, Counters& c, int& last_errno, RecvOne recv_one) noexcept {
    for (;;) {
        switch (recv_one()) {
            case RxResult::frame: return count_received(out, c);
            case RxResult::not_ours: continue;
            case RxResult::error: return status_from_errno(last_errno);
            case RxResult::empty: return Status::timed_out;
        }
    }
}

template <class RecvOne>
Status receive_until(int fd, WaitMode mode, MonoNs deadline, const Received& out, Counters& c, int& last_errno,
                     RecvOne recv_one) noexcept {
    for (;;) {
        if (const Status s = receive_queued(out, c, last_errno, recv_one); s != Status::timed_out) return s;
        if (mode == WaitMode::spin) {
            if (rt::now_ns() < deadline) {
#if defined(__x86_64__) || defined(__i386__)
                __builtin_ia32_pause();  // spin-wait hint to the CPU (and to the hypervisor's PLE)
#endif
                continue;
            }
            ++c.timed_out;
            return Status::timed_out;
        }
        const int w = wait_readable(fd, deadline);
        if (w == 0) {
            ++c.timed_out;
            return Status::timed_out;
        }
        if (w < 0) {
            last_errno = -w;
            return status_from_errno(last_errno);
        }
    }
}

// Map a SO_TIMESTAMPNS (CLOCK_REALTIME) stamp to CLOCK_MONOTONIC using the current offset
// between the two clocks (two vDSO reads; a clock step between arrival and now shows up here).
MonoNs realtime_to_monotonic(std::int64_t realtime_ns) noexcept;

}  // namespace vdc::drv
