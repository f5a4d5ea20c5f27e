#include "soak.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "vdcbus/support/number_field.hpp"
#include "vdcbus/support/percentile.hpp"

namespace vdc::hil {
namespace {

using nlohmann::json;

// "VmRSS:	  12345 kB" -> 12345.
std::optional<std::int64_t> status_kib(const std::string& line, const char* key) {
    const std::size_t k = std::char_traits<char>::length(key);
    if (line.compare(0, k, key) != 0) return std::nullopt;
    std::istringstream s(line.substr(k));
    std::int64_t v = 0;
    return s >> v ? std::optional<std::int64_t>(v) : std::nullopt;
}

const json& field(const json& j, const char* key) {
    static const json null_value;
    return j.is_object() && j.contains(key) ? j.at(key) : null_value;
}

std::string cell(const json& v, int precision = 4) {
    if (v.is_null()) return "n/a";
    if (v.is_number_integer() || v.is_number_unsigned()) return std::to_string(v.get<std::int64_t>());
    if (v.is_number()) {
        std::ostringstream s;
        s << std::setprecision(precision) << v.get<double>();
        return s.str();
    }
    return v.is_string() ? v.get<std::string>() : v.dump();
}

}  // namespace

std::optional<ProcMemory> read_proc_memory(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/status");
    if (!f) return std::nullopt;
    ProcMemory m;
    bool rss = false, hwm = false;
    std::string line;
    while (std::getline(f, line)) {
        if (auto v = status_kib(line, "VmRSS:")) m.rss_kib = *v, rss = true;
        if (auto v = status_kib(line, "VmHWM:")) m.hwm_kib = *v, hwm = true;
    }
    // A zombie (exited, not reaped yet) has no Vm lines: it is gone.
    if (!rss || !hwm) return std::nullopt;
    return m;
}

void MasterLogTail::poll() {
    std::ifstream f(path_, std::ios::binary);
    if (!f) return;
    f.seekg(static_cast<std::streamoff>(offset_));
    std::string chunk((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    offset_ += chunk.size();
    partial_ += chunk;
    std::size_t from = 0;
    for (;;) {
        const std::size_t nl = partial_.find('\n', from);
        if (nl == std::string::npos) break;
        const std::string_view line(partial_.data() + from, nl - from);
        from = nl + 1;
        const auto fields = support::split_csv_line(line);
        if (!lost_column_) {
            for (std::size_t c = 0; c < fields.size(); ++c)
                if (fields[c] == "lost_replies") lost_column_ = c;
            if (!lost_column_) throw std::runtime_error(path_ + ": no lost_replies column in its header");
            continue;
        }
        if (*lost_column_ >= fields.size())
            throw std::runtime_error(path_ + ": a row has no field " + std::to_string(*lost_column_ + 1));
        const double lost = support::parse_finite_double(fields[*lost_column_], path_, cycles_ + 2, *lost_column_ + 1);
        ++cycles_;
        lost_ += static_cast<std::uint64_t>(std::max(0.0, lost));
    }
    partial_.erase(0, from);
}

double theil_sen_slope(std::span<const double> t, std::span<const double> y) {
    std::vector<double> slopes;
    const std::size_t n = std::min(t.size(), y.size());
    slopes.reserve(n * (n > 0 ? n - 1 : 0) / 2);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j)
            if (t[j] != t[i]) slopes.push_back((y[j] - y[i]) / (t[j] - t[i]));
    return slopes.empty() ? 0.0 : support::percentile(slopes, 50);
}

SoakSampler::SoakSampler(double sample_every_s, double rate_hz) : every_s_(sample_every_s), rate_hz_(rate_hz) {}

void SoakSampler::add_process(const std::string& role, const std::string& name, pid_t pid, int module) {
    Process p;
    p.role = role;
    p.name = name;
    p.pid = pid;
    p.module = module;
    procs_.push_back(std::move(p));
}

void SoakSampler::set_master_log(const std::string& path) {
    if (!log_ || log_->path() != path) log_.emplace(path);
}

void SoakSampler::poll_log(bool series) {
    if (!log_ || !log_error_.empty()) return;
    try {
        log_->poll();
    } catch (const std::exception& e) {
        log_error_ = e.what();
        return;
    }
    if (series) loss_.push_back({log_->cycles(), log_->lost()});
}

void SoakSampler::read_all(std::int64_t now_ns, bool series) {
    const double t = 1e-9 * static_cast<double>(now_ns - start_ns_);
    for (Process& p : procs_) {
        const auto m = read_proc_memory(p.pid);
        if (!m) continue;
        if (!p.first) p.first = m;
        p.last = m;
        p.last_t_s = t;
        p.max_rss_kib = std::max(p.max_rss_kib, m->rss_kib);
        if (series) {
            p.t_s.push_back(t);
            p.rss_kib.push_back(m->rss_kib);
        }
    }
}

void SoakSampler::start(std::int64_t now_ns) {
    start_ns_ = now_ns;
    next_ns_ = now_ns + static_cast<std::int64_t>(every_s_ * 1e9);
    read_all(now_ns, true);
    poll_log(true);
}

void SoakSampler::tick(std::int64_t now_ns, bool final_stretch) {
    if (start_ns_ < 0 || end_ns_ >= 0) return;
    if (now_ns >= next_ns_) {
        // The next sample on the grid (not now + every: a late tick does not shift the rest).
        while (next_ns_ <= now_ns) next_ns_ += static_cast<std::int64_t>(every_s_ * 1e9);
        read_all(now_ns, true);
        poll_log(true);
    } else if (final_stretch && now_ns >= next_dense_ns_) {
        next_dense_ns_ = now_ns + 100'000'000;
        read_all(now_ns, false);
    }
}

void SoakSampler::end(std::int64_t now_ns) {
    if (start_ns_ < 0 || end_ns_ >= 0) return;
    end_ns_ = now_ns;
    read_all(now_ns, true);
}

json SoakSampler::report(const json& master, const json& arm, const json& module_diagnostics, const SoakBounds& bounds) {
    json out = json::object();
    out["sample_every_s"] = every_s_;
    out["started"] = started();
    if (!started()) {
        out["processes"] = json::array();
        out["lost_replies"] = nullptr;
        out["failures"] = soak_failures(out, bounds);
        return out;
    }
    out["duration_s"] = 1e-9 * static_cast<double>((end_ns_ >= 0 ? end_ns_ : start_ns_) - start_ns_);

    auto rt_of = [&](const Process& p) -> std::pair<json, json> {
        if (p.role == "master") return {field(master, "rt_allocations"), field(master, "rt_first_allocation")};
        if (p.role == "sim") return {field(arm, "rt_allocations"), field(arm, "rt_first_allocation")};
        // The shared host's counters are in every module's file; a daemon's in its module's.
        const std::size_t k = p.role == "daemon" ? static_cast<std::size_t>(std::max(p.module, 1) - 1) : 0;
        if (!module_diagnostics.is_array() || k >= module_diagnostics.size()) return {json(), json()};
        const json& host = field(module_diagnostics[k], "host");
        return {field(host, "rt_allocations"), field(host, "rt_first_allocation")};
    };
    json procs = json::array();
    for (const Process& p : procs_) {
        json j{{"role", p.role}, {"name", p.name}, {"pid", p.pid}};
        if (p.role == "daemon") j["module"] = p.module;
        if (p.first && p.last) {
            j["rss_kib"] = {{"start", p.first->rss_kib},
                            {"end", p.last->rss_kib},
                            {"max", p.max_rss_kib},
                            {"growth", p.last->rss_kib - p.first->rss_kib},
                            {"max_growth", p.max_rss_kib - p.first->rss_kib}};
            j["hwm_kib"] = {{"start", p.first->hwm_kib}, {"end", p.last->hwm_kib}};
            j["end_at_s"] = p.last_t_s;
        } else {
            j["rss_kib"] = nullptr;
            j["hwm_kib"] = nullptr;
        }
        j["rss_samples"] = {{"t_s", p.t_s}, {"kib", p.rss_kib}};
        auto [allocs, first] = rt_of(p);
        j["rt_allocations"] = allocs;
        j["rt_first_allocation"] = first;
        procs.push_back(std::move(j));
    }
    out["processes"] = procs;

    // The rest of the master's log (it has exited: the file is complete).
    poll_log(true);
    json loss = json::object();
    loss["source"] = log_ ? json(log_->path()) : json(nullptr);
    if (!log_error_.empty()) loss["error"] = log_error_;
    // One rate per interval between samples, in master time (its cycles / rate): lost replies
    // in it × 60 / its length. An interval shorter than half the spacing (the last, usually)
    // is folded into the one before, so no rate rests on a few cycles.
    std::vector<LossPoint> pts;
    for (const LossPoint& p : loss_)
        if (pts.empty() || p.cycles > pts.back().cycles) pts.push_back(p);
    const auto min_cycles = static_cast<std::uint64_t>(0.5 * every_s_ * rate_hz_);
    if (pts.size() > 2 && pts.back().cycles - pts[pts.size() - 2].cycles < min_cycles) pts.erase(pts.end() - 2);
    std::vector<double> t_min, rate;
    for (std::size_t i = 1; i < pts.size(); ++i) {
        const double len_s = static_cast<double>(pts[i].cycles - pts[i - 1].cycles) / rate_hz_;
        const double mid_s = 0.5 * static_cast<double>(pts[i].cycles + pts[i - 1].cycles) / rate_hz_;
        t_min.push_back(mid_s / 60.0);
        rate.push_back(static_cast<double>(pts[i].lost - pts[i - 1].lost) * 60.0 / len_s);
    }
    const double run_min = pts.size() > 1 ? static_cast<double>(pts.back().cycles - pts.front().cycles) / rate_hz_ / 60.0 : 0.0;
    double mean = 0.0;
    if (run_min > 0) mean = static_cast<double>(pts.back().lost - pts.front().lost) / run_min;
    loss["total"] = log_ ? json(log_->lost()) : json(nullptr);
    loss["cycles"] = log_ ? json(log_->cycles()) : json(nullptr);
    loss["t_min"] = t_min;
    loss["per_minute"] = rate;
    loss["first_per_minute"] = rate.empty() ? json(nullptr) : json(rate.front());
    loss["last_per_minute"] = rate.empty() ? json(nullptr) : json(rate.back());
    loss["mean_per_minute"] = pts.size() > 1 ? json(mean) : json(nullptr);
    const bool trend = rate.size() >= 2;
    const double slope = trend ? theil_sen_slope(t_min, rate) : 0.0;
    loss["slope_per_minute_per_minute"] = trend ? json(slope) : json(nullptr);
    loss["trend_rise_per_minute"] = trend ? json(slope * run_min) : json(nullptr);
    out["lost_replies"] = loss;
    out["bounds"] = {{"rss_growth_kib", bounds.rss_growth_kib},
                     {"loss_trend_per_min", bounds.loss_trend_per_min},
                     {"loss_trend_fraction", bounds.loss_trend_fraction}};
    out["failures"] = soak_failures(out, bounds);
    return out;
}

std::vector<std::string> soak_failures(const json& soak, const SoakBounds& b) {
    std::vector<std::string> f;
    if (!field(soak, "started").is_boolean() || !field(soak, "started").get<bool>()) {
        f.push_back("no soak samples: the arm was never enabled");
        return f;
    }
    const json& procs = field(soak, "processes");
    if (!procs.is_array() || procs.empty()) f.push_back("no process was sampled");
    for (const json& p : procs.is_array() ? procs : json::array()) {
        const std::string who = cell(field(p, "role")) + " (" + cell(field(p, "name")) + ")";
        const json& a = field(p, "rt_allocations");
        if (!a.is_number())
            f.push_back(who + ": rt_allocations unknown (its report did not say)");
        else if (a.get<double>() > 0)
            f.push_back(who + ": " + cell(a) + " heap allocations in the real-time loop, the first: " +
                        field(p, "rt_first_allocation").dump());
        const json& rss = field(p, "rss_kib");
        if (!rss.is_object()) {
            f.push_back(who + ": its memory was never read");
            continue;
        }
        for (const char* k : {"growth", "max_growth"})
            if (field(rss, k).get<std::int64_t>() > b.rss_growth_kib)
                f.push_back(who + ": RSS " + (std::string(k) == "growth" ? "grew" : "peaked") + " by " +
                            cell(field(rss, k)) + " KiB from " + cell(field(rss, "start")) + " KiB (bound " +
                            std::to_string(b.rss_growth_kib) + " KiB)");
    }
    const json& loss = field(soak, "lost_replies");
    if (!loss.is_object()) {
        f.push_back("no lost-reply figures");
    } else if (loss.contains("error")) {
        f.push_back("lost replies: " + cell(field(loss, "error")));
    } else if (field(loss, "trend_rise_per_minute").is_number()) {
        const double rise = field(loss, "trend_rise_per_minute").get<double>();
        const double mean = field(loss, "mean_per_minute").is_number() ? field(loss, "mean_per_minute").get<double>() : 0;
        const double bound = std::max(b.loss_trend_per_min, b.loss_trend_fraction * mean);
        if (rise > bound)
            f.push_back("lost replies per minute rise by " + cell(rise) + " over the run (trend), bound " + cell(bound) +
                        " (mean " + cell(mean) + "/min)");
    }
    return f;
}

std::string soak_table(const json& soak) {
    std::ostringstream s;
    s << "soak: " << cell(field(soak, "duration_s")) << " s from the arm's enable, a sample every "
      << cell(field(soak, "sample_every_s")) << " s\n";
    s << std::left << std::setw(34) << "  process" << std::right << std::setw(11) << "rss start" << std::setw(10)
      << "end" << std::setw(10) << "max" << std::setw(9) << "KiB" << std::setw(16) << "rt_allocations\n";
    const json& procs = field(soak, "processes");
    for (const json& p : procs.is_array() ? procs : json::array()) {
        const json& rss = field(p, "rss_kib");
        std::string who = cell(field(p, "role"));
        if (field(p, "module").is_number()) who += " " + cell(field(p, "module"));
        who += " (pid " + cell(field(p, "pid")) + ")";
        s << "  " << std::left << std::setw(32) << who << std::right << std::setw(11) << cell(field(rss, "start"))
          << std::setw(10) << cell(field(rss, "end")) << std::setw(10) << cell(field(rss, "max")) << std::setw(9) << ""
          << std::setw(15) << cell(field(p, "rt_allocations")) << "\n";
    }
    const json& loss = field(soak, "lost_replies");
    s << "  lost replies per minute: first " << cell(field(loss, "first_per_minute")) << ", last "
      << cell(field(loss, "last_per_minute")) << ", mean " << cell(field(loss, "mean_per_minute")) << ", slope "
      << cell(field(loss, "slope_per_minute_per_minute")) << " /min per min (total " << cell(field(loss, "total"))
      << " in " << cell(field(loss, "cycles")) << " cycles)\n";
    const json& f = field(soak, "failures");
    if (f.is_array() && !f.empty()) {
        for (const json& x : f) s << "  SOAK FAILURE: " << cell(x) << "\n";
    } else {
        s << "  soak: pass\n";
    }
    return s.str();
}

}  // namespace vdc::hil
