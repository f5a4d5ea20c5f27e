#include "recovery.hpp"

#include <cmath>

#include "csv_table.hpp"

namespace vdc::hil {
namespace {
using nlohmann::json;

json seconds_or_null(std::optional<std::int64_t> ns) { return ns ? json(1e-9 * static_cast<double>(*ns)) : json(nullptr); }
json value_or_null(std::optional<double> v) { return v ? json(*v) : json(nullptr); }

std::optional<std::int64_t> diff(std::optional<std::int64_t> later, std::optional<std::int64_t> earlier) {
    if (!later || !earlier) return std::nullopt;
    return *later - *earlier;
}

// The first event named `name` at index >= from, preferring one that names `address`.
const MasterEvent* first_of(const std::vector<const MasterEvent*>& events, const std::string& name, int address,
                            std::int64_t not_before_ns = INT64_MIN) {
    const MasterEvent* any = nullptr;
    for (const MasterEvent* e : events) {
        if (e->event != name || e->t_ns < not_before_ns) continue;
        if (e->address && *e->address == address) return e;
        if (!any && !e->address) any = e;
    }
    return any;
}

// The (real-valued) cycle index at time t_ns, from an event's (cycle, t_ns).
double cycle_at(const MasterEvent& anchor, std::int64_t t_ns, double period_s) {
    return static_cast<double>(anchor.cycle) + 1e-9 * static_cast<double>(t_ns - anchor.t_ns) / period_s;
}
std::int64_t time_of_cycle(const MasterEvent& anchor, double cycle, double period_s) {
    return anchor.t_ns + static_cast<std::int64_t>(std::llround((cycle - static_cast<double>(anchor.cycle)) * period_s * 1e9));
}

// The first row whose cycle is >= c.
std::size_t first_row_from(const TrackingLog& log, double c) {
    std::size_t i = 0;
    while (i < log.rows() && static_cast<double>(log.cycle[i]) < c) ++i;
    return i;
}

}  // namespace

std::vector<MasterEvent> master_events(const json& report) {
    std::vector<MasterEvent> out;
    if (!report.is_object() || !report.contains("events") || !report["events"].is_array()) return out;
    for (const json& e : report["events"]) {
        if (!e.is_object() || !e.contains("t_ns") || !e["t_ns"].is_number_integer() || !e.contains("cycle") ||
            !e["cycle"].is_number_integer())
            continue;
        MasterEvent m;
        m.event = e.value("event", std::string{});
        m.t_ns = e["t_ns"].get<std::int64_t>();
        m.cycle = e["cycle"].get<std::int64_t>();
        if (e.contains("address") && e["address"].is_number_integer()) m.address = e["address"].get<int>();
        m.raw = e;
        out.push_back(std::move(m));
    }
    return out;
}

TrackingLog read_tracking_log(const std::string& master_csv) {
    const CsvTable t = CsvTable::read(master_csv);
    TrackingLog log;
    const std::size_t cycle = t.column("cycle");
    std::vector<std::size_t> q, q_des;
    for (std::size_t k = 1; t.has("q_" + std::to_string(k)); ++k) {
        q.push_back(t.column("q_" + std::to_string(k)));
        q_des.push_back(t.column("q_des_" + std::to_string(k)));
    }
    if (q.empty()) throw std::runtime_error(master_csv + " has no column q_1");
    const auto held = t.find("held");
    log.joints = q.size();
    for (std::size_t r = 0; r < t.rows(); ++r) {
        double ss = 0.0;
        for (std::size_t k = 0; k < q.size(); ++k) {
            const double e = t.at(r, q_des[k]) - t.at(r, q[k]);
            ss += e * e;
        }
        log.cycle.push_back(static_cast<std::int64_t>(std::llround(t.at(r, cycle))));
        log.sum_sq.push_back(ss);
        log.held.push_back(held && t.at(r, *held) != 0.0 ? 1 : 0);
    }
    return log;
}

std::optional<double> tracking_rms(const TrackingLog& log, std::size_t from, std::size_t to) {
    double s = 0.0;
    std::size_t n = 0;
    for (std::size_t i = from; i < to && i < log.rows(); ++i) {
        if (log.held[i]) continue;
        s += log.sum_sq[i];
        ++n;
    }
    if (n == 0 || log.joints == 0) return std::nullopt;
    return std::sqrt(s / (static_cast<double>(n) * static_cast<double>(log.joints)));
}

json recovery_record(const SwapObservation& w, const std::vector<MasterEvent>& all, const TrackingLog* log) {
    std::vector<const MasterEvent*> events;
    for (const MasterEvent& e : all)
        if (e.t_ns >= w.killed_ns && (!w.until_ns || e.t_ns < *w.until_ns)) events.push_back(&e);
    const MasterEvent* hold = first_of(events, "hold", w.module);
    const std::int64_t after_hold = hold ? hold->t_ns : w.killed_ns;
    const MasterEvent* accepted = first_of(events, "replacement_accepted", w.module, after_hold);
    const MasterEvent* refused = first_of(events, "replacement_refused", w.module, after_hold);
    const MasterEvent* resumed = first_of(events, "resumed", w.module, after_hold);
    auto t = [](const MasterEvent* e) { return e ? std::optional<std::int64_t>(e->t_ns) : std::nullopt; };

    std::string serial_before = w.serial_before;
    json serial_after = nullptr;
    if (accepted) {
        if (accepted->raw.contains("serial_before") && accepted->raw["serial_before"].is_string())
            serial_before = accepted->raw["serial_before"].get<std::string>();
        if (accepted->raw.contains("serial_after")) serial_after = accepted->raw["serial_after"];
    }

    std::optional<double> rms_before, rms_after;
    std::optional<std::int64_t> tracking_ns;
    const MasterEvent* anchor = hold ? hold : (events.empty() ? nullptr : events.front());
    if (log && anchor) {
        const std::size_t kill_row = first_row_from(*log, cycle_at(*anchor, w.killed_ns, w.period_s));
        rms_before = tracking_rms(*log, 0, kill_row);
        if (resumed) {
            const std::size_t from = first_row_from(*log, static_cast<double>(resumed->cycle));
            const std::size_t to =
                w.until_ns ? first_row_from(*log, cycle_at(*resumed, *w.until_ns, w.period_s)) : log->rows();
            rms_after = tracking_rms(*log, from, to);
            // The first window of kTrackingWindowCycles rows, none held, whose RMS is within
            // twice the RMS before the kill; its end is the start of the cycle after its last row.
            if (rms_before) {
                const double bound_ss = 4.0 * *rms_before * *rms_before * static_cast<double>(log->joints) *
                                        static_cast<double>(kTrackingWindowCycles);
                double ss = 0.0;
                std::size_t held = 0;
                for (std::size_t i = from; i < to; ++i) {
                    ss += log->sum_sq[i];
                    held += log->held[i];
                    if (i >= from + kTrackingWindowCycles) {
                        ss -= log->sum_sq[i - kTrackingWindowCycles];
                        held -= log->held[i - kTrackingWindowCycles];
                    }
                    if (i + 1 >= from + kTrackingWindowCycles && held == 0 && ss <= bound_ss) {
                        tracking_ns = time_of_cycle(*resumed, static_cast<double>(log->cycle[i] + 1), w.period_s);
                        break;
                    }
                }
            }
        }
    }

    json copied = json::array();
    for (const MasterEvent* e : events) copied.push_back(e->raw);
    return json{{"module", w.module},
                {"module_name", w.module_name},
                {"killed_at_s", 1e-9 * static_cast<double>(w.killed_ns - w.enabled_ns)},
                {"spare_started_at_s", seconds_or_null(diff(w.spare_started_ns, w.enabled_ns))},
                {"time_to_hold_s", seconds_or_null(diff(t(hold), w.killed_ns))},
                {"time_to_brake_s", seconds_or_null(diff(w.braked_ns, w.killed_ns))},
                {"time_held_s", seconds_or_null(diff(t(resumed), t(hold)))},
                {"time_to_resume_s", seconds_or_null(diff(t(resumed), w.killed_ns))},
                {"time_to_tracking_s", seconds_or_null(diff(tracking_ns, w.killed_ns))},
                {"tracking_rms_before_rad", value_or_null(rms_before)},
                {"tracking_rms_after_rad", value_or_null(rms_after)},
                {"serial_before", serial_before},
                {"serial_after", serial_after},
                {"replacement", accepted ? json("accepted") : refused ? json("refused") : json(nullptr)},
                {"master_events", copied}};
}

json master_restart_record(const RestartObservation& r) {
    return json{{"killed_at_s", 1e-9 * static_cast<double>(r.killed_ns - r.enabled_ns)},
                {"new_master_started_at_s", seconds_or_null(diff(r.new_master_started_ns, r.enabled_ns))},
                {"time_to_running_s", seconds_or_null(diff(r.running_ns, r.killed_ns))},
                {"first_master_pid", r.first_master_pid},
                {"first_master_exit", r.first_master_exit},
                {"new_master_pid", r.new_master_pid},
                {"daemon_pids_at_kill", r.daemon_pids}};
}

}  // namespace vdc::hil
