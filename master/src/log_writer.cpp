#include "vdcbus/master/log_writer.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "vdcbus/rt/realtime.hpp"

namespace vdc::master {

LogWriter::LogWriter(rt::SpscRing<CycleRecord>& ring, std::size_t n, const std::string& csv_path, bool console)
    : ring_(ring), n_(n), console_(console), lost_(n, 0), late_per_(n, 0) {
    if (!csv_path.empty()) {
        csv_ = std::fopen(csv_path.c_str(), "w");
        if (!csv_) throw std::runtime_error(csv_path + ": cannot create the --log file");
        std::fprintf(csv_, "cycle,t_s");
        for (const char* p : {"q", "qd", "tau"})
            for (std::size_t k = 1; k <= n_; ++k) std::fprintf(csv_, ",%s_%zu", p, k);
        std::fprintf(csv_, ",comm_us,phase_a_us,phase_bc_us,wakeup_latency_us,missed,lost_replies\n");
    }
    comm_us_.reserve(1 << 16);
    wake_us_.reserve(1 << 16);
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
    ++cycles_;
    comm_us_.push_back(r.comm_us);
    wake_us_.push_back(r.wakeup_latency_us);
    missed_ += r.missed;
    late_ += r.late_replies;
    rejected_ += r.rejected_frames;
    for (std::size_t k = 0; k < n_; ++k) {
        lost_[k] += (r.lost_a_mask >> k) & 1u;
        lost_[k] += (r.lost_c_mask >> k) & 1u;
        late_per_[k] += r.late[k];
    }
    tracking_.add(std::span<const double>(r.q.data(), n_), std::span<const double>(r.q_d.data(), n_));
    if (csv_) {
        std::fprintf(csv_, "%llu,%.6f", static_cast<unsigned long long>(r.cycle), r.t_s);
        for (const auto* a : {&r.q, &r.q_d, &r.tau})
            for (std::size_t k = 0; k < n_; ++k) std::fprintf(csv_, ",%.9g", (*a)[k]);
        std::fprintf(csv_, ",%.3f,%.3f,%.3f,%.3f,%u,%d\n", r.comm_us, r.phase_a_us, r.phase_bc_us, r.wakeup_latency_us,
                     static_cast<unsigned>(r.missed),
                     std::popcount(r.lost_a_mask) + std::popcount(r.lost_c_mask));
    }
    // IgH style: at most one line a second.
    const std::int64_t now = rt::now_ns();
    if (console_ && now - last_console_ns_ >= 1'000'000'000) {
        last_console_ns_ = now;
        std::fprintf(stderr, "vdc-master: cycle %llu t=%.1fs comm=%.0fus wake=%.0fus missed=%llu (+%llu)\n",
                     static_cast<unsigned long long>(r.cycle), r.t_s, r.comm_us, r.wakeup_latency_us,
                     static_cast<unsigned long long>(missed_), static_cast<unsigned long long>(missed_ - console_missed_));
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
    s.comm_p50 = percentile(comm_us_, 50);
    s.comm_p99 = percentile(comm_us_, 99);
    s.comm_p999 = percentile(comm_us_, 99.9);
    s.comm_max = percentile(comm_us_, 100);
    s.wake_p50 = percentile(wake_us_, 50);
    s.wake_p99 = percentile(wake_us_, 99);
    s.wake_max = percentile(wake_us_, 100);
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
}

namespace {
std::string quoted(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') o += '\\';
        if (static_cast<unsigned char>(c) < 0x20) {
            o += ' ';
            continue;
        }
        o += c;
    }
    return o + "\"";
}
std::string num(double v) {
    if (!std::isfinite(v)) return "null";
    char b[40];
    std::snprintf(b, sizeof b, "%.6g", v);
    return b;
}
}  // namespace

std::string summary_json(const RunSummary& s) {
    std::string j = "{\n";
    j += "  \"modules\": " + std::to_string(s.modules) + ",\n";
    j += "  \"rate_hz\": " + num(s.rate_hz) + ",\n";
    j += "  \"duration_s\": " + num(s.duration_s) + ",\n";
    j += "  \"cycles\": " + std::to_string(s.cycles) + ",\n";
    j += "  \"missed_deadlines\": " + std::to_string(s.missed_deadlines) + ",\n";
    j += "  \"comm_us\": {\"p50\": " + num(s.comm_p50) + ", \"p99\": " + num(s.comm_p99) + ", \"p999\": " + num(s.comm_p999) +
         ", \"max\": " + num(s.comm_max) + "},\n";
    j += "  \"wakeup_latency_us\": {\"p50\": " + num(s.wake_p50) + ", \"p99\": " + num(s.wake_p99) + ", \"max\": " +
         num(s.wake_max) + "},\n";
    j += "  \"lost_replies\": {\"total\": " + std::to_string(s.lost_replies) + ", \"per_module\": {";
    for (std::size_t k = 0; k < s.lost_per_module.size(); ++k) {
        const std::string name = k < s.module_names.size() ? s.module_names[k] : "m" + std::to_string(k + 1);
        j += (k ? ", " : "") + quoted(name) + ": " + std::to_string(s.lost_per_module[k]);
    }
    j += "}},\n";
    j += "  \"late_replies\": " + std::to_string(s.late_replies) + ",\n";
    j += "  \"late_replies_per_module\": {";
    for (std::size_t k = 0; k < s.late_per_module.size(); ++k) {
        const std::string name = k < s.module_names.size() ? s.module_names[k] : "m" + std::to_string(k + 1);
        j += (k ? ", " : "") + quoted(name) + ": " + std::to_string(s.late_per_module[k]);
    }
    j += "},\n";
    j += "  \"rejected_frames\": " + std::to_string(s.rejected_frames) + ",\n";
    j += "  \"log_records_dropped\": " + std::to_string(s.records_dropped) + ",\n";
    j += "  \"tracking_rms_rad\": " + num(s.tracking_rms) + ",\n";
    j += "  \"tracking_max_rad\": " + num(s.tracking_max) + ",\n";
    j += "  \"tracking_rms_first_half_rad\": " + num(s.tracking_rms_first) + ",\n";
    j += "  \"tracking_rms_second_half_rad\": " + num(s.tracking_rms_second) + ",\n";
    j += "  \"controller\": " + quoted(s.controller) + ",\n";
    j += "  \"profile\": " + quoted(s.profile) + ",\n";
    j += "  \"stopped_reason\": " + (s.stopped_reason ? quoted(*s.stopped_reason) : std::string("null")) + ",\n";
    j += "  \"lost_module\": " + (s.lost_module ? quoted(*s.lost_module) : std::string("null")) + "\n";
    j += "}\n";
    return j;
}

}  // namespace vdc::master
