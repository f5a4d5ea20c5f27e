#include "vdcbus/master/log_writer.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "vdcbus/master/module_slot.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/percentile.hpp"

namespace vdc::master {

LogWriter::LogWriter(rt::SpscRing<CycleRecord>& ring, std::size_t n, const std::string& csv_path, bool console,
                     std::size_t expected_cycles)
    : ring_(ring), n_(n), console_(console), lost_(n, 0), late_per_(n, 0), last_fault_bits_(n, 0) {
    if (!csv_path.empty()) {
        csv_ = std::fopen(csv_path.c_str(), "w");
        if (!csv_) throw std::runtime_error(csv_path + ": cannot create the --cycle-log file");
        std::fprintf(csv_, "cycle,t_s");
        // q_des: the desired position (qd would read as q̇, as the code names the velocity).
        for (const char* p : {"q", "q_des", "tau"})
            for (std::size_t k = 1; k <= n_; ++k) std::fprintf(csv_, ",%s_%zu", p, k);
        std::fprintf(csv_, ",comm_us,phase_a_us,phase_bc_us,wakeup_latency_us,missed,lost_replies,held\n");
    }
    const std::size_t samples = std::max<std::size_t>(std::size_t{1} << 16, expected_cycles);
    comm_us_.reserve(samples);
    wake_us_.reserve(samples);
    tracking_.reserve(samples);
}

LogWriter::~LogWriter() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (csv_) std::fclose(csv_);
}

void LogWriter::start() { thread_ = std::thread([this] { run(); }); }

void LogWriter::run() {
    CycleRecord r;
    while (!stop_.load(std::memory_order_acquire)) {
        bool any = false;
        while (ring_.pop(r)) {
            consume(r);
            any = true;
        }
        if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    while (ring_.pop(r)) consume(r);
}

void LogWriter::consume(const CycleRecord& r) {
    const std::lock_guard<std::mutex> live(live_mutex_);
    last_ = r;
    if (r.fault_module >= 0 && static_cast<std::size_t>(r.fault_module) < n_)
        last_fault_bits_[static_cast<std::size_t>(r.fault_module)] = r.fault_bits;
    ++cycles_;
    held_ += r.held;
    // A held cycle is the A exchange alone and has no desired motion: it is logged, but kept
    // out of the communication and tracking figures (the arm's control is not running).
    if (!r.held) {
        comm_us_.push_back(r.comm_us);
        wake_us_.push_back(r.wakeup_latency_us);
        tracking_.add(std::span<const double>(r.q.data(), n_), std::span<const double>(r.q_d.data(), n_));
    }
    missed_ += r.missed;
    late_ += r.late_replies;
    rejected_ += r.rejected_frames;
    for (std::size_t k = 0; k < n_; ++k) {
        lost_[k] += (r.lost_a_mask >> k) & 1u;
        lost_[k] += (r.lost_c_mask >> k) & 1u;
        late_per_[k] += r.late[k];
    }
    if (csv_) {
        std::fprintf(csv_, "%llu,%.6f", static_cast<unsigned long long>(r.cycle), r.t_s);
        for (const auto* a : {&r.q, &r.q_d, &r.tau})
            for (std::size_t k = 0; k < n_; ++k) std::fprintf(csv_, ",%.9g", (*a)[k]);
        std::fprintf(csv_, ",%.3f,%.3f,%.3f,%.3f,%u,%d,%u\n", r.comm_us, r.phase_a_us, r.phase_bc_us, r.wakeup_latency_us,
                     static_cast<unsigned>(r.missed), std::popcount(r.lost_a_mask) + std::popcount(r.lost_c_mask),
                     static_cast<unsigned>(r.held));
    }
    // IgH style: at most one line a second.
    const std::int64_t now = rt::now_ns();
    if (console_ && now - last_console_ns_ >= 1'000'000'000) {
        last_console_ns_ = now;
        spdlog::info("cycle {} t={:.1f}s comm={:.0f}us wake={:.0f}us missed={} (+{})", r.cycle, r.t_s, r.comm_us,
                     r.wakeup_latency_us, missed_, missed_ - console_missed_);
        console_missed_ = missed_;
    }
}

void LogWriter::finish(RunSummary& s) {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    CycleRecord r;
    while (ring_.pop(r)) consume(r);
    if (csv_) std::fflush(csv_);
    s.cycles = cycles_;
    s.missed_deadlines = missed_;
    s.comm_p50 = support::percentile(comm_us_, 50);
    s.comm_p99 = support::percentile(comm_us_, 99);
    s.comm_p999 = support::percentile(comm_us_, 99.9);
    s.comm_max = support::percentile(comm_us_, 100);
    s.wake_p50 = support::percentile(wake_us_, 50);
    s.wake_p99 = support::percentile(wake_us_, 99);
    s.wake_max = support::percentile(wake_us_, 100);
    s.lost_per_module = lost_;
    s.lost_replies = 0;
    for (auto v : lost_) s.lost_replies += v;
    s.tracking_rms = tracking_.rms();
    s.tracking_max = tracking_.max_abs();
    s.tracking_rms_first = tracking_.rms_first_half();
    s.tracking_rms_second = tracking_.rms_second_half();
    s.late_replies = late_;
    s.late_per_module = late_per_;
    s.rejected_frames = rejected_;
    s.records_dropped = ring_.dropped();
    s.held_cycles = held_;
}

nlohmann::ordered_json LogWriter::live_status(std::span<const std::string> names, std::span<const std::string> stations,
                                              std::size_t window) const {
    using nlohmann::ordered_json;
    std::vector<double> comm, wake;
    ordered_json j;
    {
        const std::lock_guard<std::mutex> live(live_mutex_);
        const std::size_t from = comm_us_.size() > window ? comm_us_.size() - window : 0;
        comm.assign(comm_us_.begin() + static_cast<std::ptrdiff_t>(from), comm_us_.end());
        wake.assign(wake_us_.begin() + static_cast<std::ptrdiff_t>(from), wake_us_.end());
        j["cycle"] = cycles_ > 0 ? ordered_json(last_.cycle) : ordered_json();
        j["t_s"] = last_.t_s;
        j["held"] = last_.held != 0;
        j["cycles_logged"] = cycles_;
        j["held_cycles"] = held_;
        j["missed_deadlines"] = missed_;
        std::uint64_t lost = 0;
        for (auto v : lost_) lost += v;
        j["lost_replies"] = lost;
        j["late_replies"] = late_;
        j["rejected_frames"] = rejected_;
        j["records_dropped"] = ring_.dropped();
        j["tracking_rms"] = tracking_.rms();
        ordered_json mods = ordered_json::array();
        for (std::size_t k = 0; k < n_; ++k) {
            ordered_json m;
            m["name"] = k < names.size() ? names[k] : "m" + std::to_string(k + 1);
            m["station"] = k < stations.size() ? stations[k] : "";
            m["state"] = cycles_ > 0 ? to_string(static_cast<SlotState>(last_.slot_state[k])) : "configured";
            m["lost_replies"] = lost_[k];
            m["late_replies"] = late_per_[k];
            m["fault_bits"] = last_fault_bits_[k];
            m["faults"] = proto::fault_text(last_fault_bits_[k]);
            m["q"] = last_.q[k];
            m["q_d"] = last_.q_d[k];
            m["tau"] = last_.tau[k];
            mods.push_back(std::move(m));
        }
        j["modules"] = std::move(mods);
    }
    // The percentiles outside the lock: the logger goes on meanwhile.
    auto figures = [](std::vector<double>& v) {
        std::sort(v.begin(), v.end());
        return ordered_json{{"p50", support::percentile_of_sorted(v, 50)},
                            {"p99", support::percentile_of_sorted(v, 99)},
                            {"p999", support::percentile_of_sorted(v, 99.9)},
                            {"max", support::percentile_of_sorted(v, 100)}};
    };
    j["window_cycles"] = comm.size();
    j["comm_us"] = figures(comm);
    j["wake_us"] = figures(wake);
    return j;
}

nlohmann::ordered_json summary_object(const RunSummary& s) {
    using nlohmann::ordered_json;
    auto per_module = [&](const std::vector<std::uint64_t>& v) {
        ordered_json o = ordered_json::object();
        for (std::size_t k = 0; k < v.size(); ++k)
            o[k < s.module_names.size() ? s.module_names[k] : "m" + std::to_string(k + 1)] = v[k];
        return o;
    };
    auto text_or_null = [](const std::optional<std::string>& t) { return t ? ordered_json(*t) : ordered_json(); };
    const MasterCounters& m = s.master_side;
    ordered_json events = ordered_json::array();
    for (const RecoveryEvent& e : s.events) {
        ordered_json j = {{"event", to_string(e.kind)},
                          {"t_ns", e.t_ns},
                          {"cycle", e.cycle},
                          {"module", e.module >= 0 ? ordered_json(e.module_name.view()) : ordered_json()},
                          {"address", e.module >= 0 ? ordered_json(e.module + 1) : ordered_json()},
                          {"reason", e.reason.view()}};
        if (e.kind == RecoveryKind::replacement_accepted) {
            j["serial_before"] = e.serial_before.view();
            j["serial_after"] = e.serial_after.view();
        }
        if (e.kind == RecoveryKind::replacement_refused) {
            j["serial_offered"] = e.serial_after.view();
            j["field"] = e.field.empty() ? ordered_json() : ordered_json(e.field.view());
            j["expected"] = e.field.empty() ? ordered_json() : ordered_json(e.expected.view());
            j["got"] = e.field.empty() ? ordered_json() : ordered_json(e.got.view());
        }
        events.push_back(std::move(j));
    }
    // NaN or inf (a run with no samples) is written as null by nlohmann::json.
    return {
        {"modules", s.modules},
        {"rate_hz", s.rate_hz},
        {"duration_s", s.duration_s},
        {"cycles", s.cycles},
        {"missed_deadlines", s.missed_deadlines},
        {"comm_us", {{"p50", s.comm_p50}, {"p99", s.comm_p99}, {"p999", s.comm_p999}, {"max", s.comm_max}}},
        {"wakeup_latency_us", {{"p50", s.wake_p50}, {"p99", s.wake_p99}, {"max", s.wake_max}}},
        {"lost_replies", {{"total", s.lost_replies}, {"per_module", per_module(s.lost_per_module)}}},
        {"late_replies", s.late_replies},
        {"late_replies_per_module", per_module(s.late_per_module)},
        {"rejected_frames", s.rejected_frames},
        {"log_records_dropped", s.records_dropped},
        {"tracking_rms_rad", s.tracking_rms},
        {"tracking_max_rad", s.tracking_max},
        {"tracking_rms_first_half_rad", s.tracking_rms_first},
        {"tracking_rms_second_half_rad", s.tracking_rms_second},
        {"controller", s.controller},
        {"profile", s.profile},
        {"bus", s.bus},
        {"stopped_reason", text_or_null(s.stopped_reason)},
        {"lost_module", text_or_null(s.lost_module)},
        {"master_side",
         {{"send_errors", m.send_errors},
          {"encode_errors", m.encode_errors},
          {"kernel_drops", m.kernel_drops},
          {"rejected_frames", m.rejected_frames},
          {"late_replies", m.late_replies},
          {"duplicate_replies", m.duplicate_replies},
          {"auth_no_tag", m.auth_no_tag},
          {"auth_wrong_key", m.auth_wrong_key},
          {"auth_bad_tag", m.auth_bad_tag},
          {"auth_no_session", m.auth_no_session},
          {"management_not_newer", m.management_not_newer}}},
        {"on_loss", s.on_loss},
        {"held_cycles", s.held_cycles},
        {"ended_held", s.ended_held},
        {"events", events},
    };
}

std::string summary_json(const RunSummary& s) { return support::json_text(summary_object(s)); }

}  // namespace vdc::master
