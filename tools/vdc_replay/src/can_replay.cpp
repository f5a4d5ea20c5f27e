#include "can_replay.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "can_selection.hpp"
#include "candump.hpp"
#include "frame.hpp"
#include "vdcbus/drivers/can_transport.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace vdc::replay {
namespace {

int fail(const std::string& msg) {
    spdlog::error("{}", msg);
    return 2;
}

// Sleeps until `deadline` (CLOCK_MONOTONIC) in steps of at most 100 ms, so that a signal ends a
// long gap of the log promptly.
void sleep_until(std::int64_t deadline, const volatile std::sig_atomic_t& stop) {
    constexpr std::int64_t kStep = 100'000'000;
    while (!stop) {
        const std::int64_t now = rt::now_ns();
        if (now >= deadline) return;
        rt::sleep_until_ns(deadline - now > kStep ? now + kStep : deadline);
    }
}

// One CAN_RAW socket per kind of frame the log holds (classic, FD, FD with bit-rate switch):
// CanTransport sets the frame's format from its configuration. Frames of all kinds leave in the
// order they are sent, as every socket queues to the same interface.
class CanSenders {
public:
    explicit CanSenders(std::string interface) : interface_(std::move(interface)) {}
    // Throws drv::TransportError (no such interface, not CAN, not FD-capable for an FD frame).
    drv::CanTransport& for_frame(const dump::CanRecord& r) {
        const int kind = !r.fd ? 0 : (r.fd_flags & dump::kCanFdBrs) ? 2 : 1;
        auto& t = by_kind_[static_cast<std::size_t>(kind)];
        if (!t) {
            drv::CanConfig c;
            c.interface = interface_;
            c.fd = kind != 0;
            c.bitrate_switch = kind == 2;
            // Nothing to receive: one filter no standard frame passes (an extended id), no error frames.
            c.filters = {{dump::kCanEffFlag | dump::kCanEffMask, dump::kCanEffFlag | dump::kCanEffMask}};
            c.error_mask = 0;
            t = std::make_unique<drv::CanTransport>(c);
        }
        return *t;
    }

private:
    std::string interface_;
    std::array<std::unique_ptr<drv::CanTransport>, 3> by_kind_;
};

}  // namespace

int replay_candump(const CanReplayOptions& o, const volatile std::sig_atomic_t& stop) {
    // The whole log first: a message's type is known only from its last segment, and its
    // first segment is due before that.
    dump::CandumpReader reader(o.log);
    if (!reader.ok()) return fail(reader.error());
    std::vector<dump::CanRecord> log;
    for (dump::CanRecord r;;) {
        const auto next = reader.next(r);
        if (next == dump::CandumpReader::Next::end) break;
        if (next == dump::CandumpReader::Next::error) return fail(reader.error());
        log.push_back(r);
    }
    const std::vector<CanFrameChoice> choice = choose_can_frames(log, o.types);

    CanSenders senders(o.interface);
    try {
        // Open the kinds the selected frames need now, so that a wrong interface is an input
        // error before anything is sent.
        bool any = false;
        for (std::size_t i = 0; i < log.size(); ++i)
            if (choice[i].verdict == Verdict::send) {
                senders.for_frame(log[i]);
                any = true;
            }
        if (!any) senders.for_frame(dump::CanRecord{});  // nothing to send, but the interface must be CAN
    } catch (const std::exception& e) {
        return fail(o.interface + ": " + e.what());
    }
    if (o.priority > 0) {
        rt::RealtimeSettings rs;
        rs.priority = o.priority;
        const rt::RealtimeReport rr = rt::apply_realtime(rs);
        if (!rr.warnings.empty()) spdlog::warn("{}", rr.warnings);
    }

    std::uint64_t sent = 0, skipped = 0, errors = 0;
    std::map<std::string, std::uint64_t> skipped_by_reason, sent_by_type, errors_by_reason;
    std::uint64_t messages_sent = 0;
    std::int64_t max_late_ns = 0;
    std::optional<std::int64_t> start_ns, first_capture_ns;
    const std::int64_t begin_ns = rt::now_ns();
    std::size_t records = 0;
    for (std::size_t i = 0; i < log.size() && !stop && (o.count < 0 || static_cast<long long>(sent) < o.count); ++i) {
        ++records;
        const dump::CanRecord& r = log[i];
        if (choice[i].verdict != Verdict::send) {
            ++skipped;
            ++skipped_by_reason[verdict_name(choice[i].verdict)];
            continue;
        }
        if (!start_ns) {
            start_ns = rt::now_ns();
            first_capture_ns = r.timestamp_ns;
        }
        const std::int64_t due = due_ns(o.pacing, *start_ns, *first_capture_ns, r.timestamp_ns, sent);
        sleep_until(due, stop);
        if (stop) break;
        if (o.pacing.mode != Pacing::Mode::fast) max_late_ns = std::max(max_late_ns, rt::now_ns() - due);
        drv::CanTransport& t = senders.for_frame(r);
        const std::span<const std::uint8_t> data(r.data.data(), r.len);
        const drv::Address to{{}, r.can_id};
        drv::Status st = t.send(to, data);
        for (int retry = 0; st == drv::Status::tx_queue_full && retry < 100; ++retry) {
            std::this_thread::sleep_for(std::chrono::microseconds(50));
            st = t.send(to, data);
        }
        const char* tname = dump::type_name(choice[i].type);
        if (st != drv::Status::ok) {
            if (errors_by_reason[drv::to_string(st)]++ == 0)
                spdlog::warn("{} on {:03X}: send on {} failed: {} (further ones counted, not logged)", tname,
                             r.can_id, o.interface, drv::to_string(st));
            ++errors;
            continue;
        }
        ++sent;
        ++sent_by_type[tname];
        if (r.data[0] & proto::kSegLast) ++messages_sent;
    }
    const double elapsed_s = static_cast<double>(rt::now_ns() - begin_ns) * 1e-9;
    spdlog::info("{}: {} frames, {} sent ({} messages), {} skipped, {} errors in {:.3f} s", o.log, records, sent,
                 messages_sent, skipped, errors, elapsed_s);
    if (o.json) {
        nlohmann::ordered_json j;
        j["file"] = o.log;
        j["format"] = "candump";
        j["interface"] = o.interface;
        j["pacing"] = o.pacing.mode == Pacing::Mode::fast    ? "fast"
                      : o.pacing.mode == Pacing::Mode::timed ? "timed"
                                                             : "rate";
        j["records"] = records;
        j["sent"] = sent;
        j["messages_sent"] = messages_sent;
        j["skipped"] = skipped;
        j["errors"] = errors;
        j["sent_by_type"] = sent_by_type;  // frames (segments) per message type
        j["skipped_by_reason"] = skipped_by_reason;
        j["errors_by_reason"] = errors_by_reason;
        j["max_late_us"] = static_cast<double>(max_late_ns) * 1e-3;
        j["elapsed_s"] = elapsed_s;
        j["interrupted"] = stop != 0;
        try {
            support::write_json(j, o.json_out);
        } catch (const std::exception& e) {
            return fail(e.what());
        }
    }
    return errors ? 1 : 0;
}

}  // namespace vdc::replay
