#include "cyclictest.hpp"

#include <signal.h>
#include <stdlib.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "vdcbus/support/percentile.hpp"

namespace vdc::hil {
namespace {

// The unsigned integers of a line, in order (e.g. "000012 000345" or " 00034 00051").
std::vector<std::uint64_t> numbers(std::string_view s) {
    std::vector<std::uint64_t> out;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
        if (i == s.size()) break;
        std::uint64_t v = 0;
        const auto r = std::from_chars(s.data() + i, s.data() + s.size(), v);
        if (r.ec != std::errc() || (r.ptr != s.data() + s.size() && *r.ptr != ' ' && *r.ptr != '\t' && *r.ptr != '\r'))
            throw std::runtime_error("cyclictest histogram: not a number in '" + std::string(s) + "'");
        out.push_back(v);
        i = static_cast<std::size_t>(r.ptr - s.data());
    }
    return out;
}

bool starts_with(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

// support::percentile's nearest rank, the value of the rank-th smallest sample. Buckets hold
// whole-µs samples; overflows rank above them all.
double percentile(const std::vector<std::uint64_t>& buckets, std::uint64_t samples, std::uint64_t max_us, double p) {
    const std::uint64_t rank = support::nearest_rank(samples, p);
    std::uint64_t cum = 0;
    for (std::size_t b = 0; b < buckets.size(); ++b) {
        cum += buckets[b];
        if (cum >= rank) return static_cast<double>(b);
    }
    return static_cast<double>(max_us);  // among the overflows
}

std::string slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) return {};
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

}  // namespace

CyclictestResult parse_cyclictest_histogram(std::string_view text) {
    std::vector<std::uint64_t> buckets;
    bool have_max = false, have_overflows = false;
    std::uint64_t max_us = 0, overflows = 0;
    while (!text.empty()) {
        const std::size_t eol = text.find('\n');
        std::string_view line = text.substr(0, eol);
        text = eol == std::string_view::npos ? std::string_view{} : text.substr(eol + 1);
        if (line.empty() || line == "\r") continue;
        if (line[0] == '#') {
            if (starts_with(line, "# Max Latencies:")) {
                for (std::uint64_t v : numbers(line.substr(16))) max_us = std::max(max_us, v);
                have_max = true;
            } else if (starts_with(line, "# Histogram Overflows:")) {
                for (std::uint64_t v : numbers(line.substr(22))) overflows += v;
                have_overflows = true;
            }
            continue;  // "# Histogram", "# Total:", "# Min/Avg Latencies:", overflow cycle lists, …
        }
        const std::vector<std::uint64_t> v = numbers(line);
        if (v.size() < 2)
            throw std::runtime_error("cyclictest histogram: bucket line without a count: '" + std::string(line) + "'");
        if (v[0] > 10'000'000) throw std::runtime_error("cyclictest histogram: bucket " + std::to_string(v[0]) + " out of range");
        if (buckets.size() <= v[0]) buckets.resize(v[0] + 1, 0);
        for (std::size_t i = 1; i < v.size(); ++i) buckets[v[0]] += v[i];
    }
    if (buckets.empty()) throw std::runtime_error("cyclictest histogram: no buckets (is this cyclictest --histogram output?)");
    if (!have_max) throw std::runtime_error("cyclictest histogram: no '# Max Latencies' line (output cut short?)");
    CyclictestResult r;
    for (std::uint64_t c : buckets) r.samples += c;
    r.overflows = have_overflows ? overflows : 0;
    r.samples += r.overflows;
    if (r.samples == 0) throw std::runtime_error("cyclictest histogram: no samples");
    r.max_us = static_cast<double>(max_us);
    r.p50_us = percentile(buckets, r.samples, max_us, 50.0);
    r.p99_us = percentile(buckets, r.samples, max_us, 99.0);
    return r;
}

Cyclictest::Cyclictest(CyclictestOptions options) : options_(std::move(options)) {}

Cyclictest::~Cyclictest() {
    child_.reset();  // SIGKILLs and reaps one still running
    if (temporary_dir_) {
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
}

std::vector<std::string> Cyclictest::command(const CyclictestOptions& o, const std::string& histfile) {
    if (o.priority < 1 || o.priority > 99) throw std::runtime_error("cyclictest: priority must be 1..99");
    if (o.cpu < 0) throw std::runtime_error("cyclictest: cpu must be >= 0");
    if (o.interval_us < 1) throw std::runtime_error("cyclictest: interval must be >= 1 us");
    if (o.histogram_us < 1) throw std::runtime_error("cyclictest: histogram must be >= 1 us");
    if (!(o.duration_s >= 0.0)) throw std::runtime_error("cyclictest: duration must be >= 0");
    std::vector<std::string> a{o.binary,
                               "--quiet",
                               "--policy=fifo",
                               "--priority=" + std::to_string(o.priority),
                               "--affinity=" + std::to_string(o.cpu),
                               "--interval=" + std::to_string(o.interval_us),
                               "--histogram=" + std::to_string(o.histogram_us),
                               "--histfile=" + histfile};
    if (o.duration_s > 0.0) {
        const auto loops = std::max<long long>(1, std::llround(o.duration_s * 1e6 / o.interval_us));
        a.push_back("--loops=" + std::to_string(loops));
    }
    if (o.mlockall) a.push_back("--mlockall");
    if (!o.tune_system) a.push_back("--default-system");
    return a;
}

void Cyclictest::start() {
    if (child_) throw std::runtime_error("cyclictest: already started");
    if (options_.work_dir.empty()) {
        std::string tmpl = (std::filesystem::temp_directory_path() / "vdc-cyclictest-XXXXXX").string();
        if (::mkdtemp(tmpl.data()) == nullptr)
            throw std::runtime_error(std::string("cyclictest: cannot create a temporary directory: ") + std::strerror(errno));
        dir_ = tmpl;
        temporary_dir_ = true;
    } else {
        dir_ = options_.work_dir;
        std::filesystem::create_directories(dir_);
    }
    histfile_ = (std::filesystem::path(dir_) / "cyclictest-hist.txt").string();
    log_ = (std::filesystem::path(dir_) / "cyclictest.log").string();
    std::error_code ec;
    std::filesystem::remove(histfile_, ec);  // never read an earlier run's histogram
    argv_ = command(options_, histfile_);
    child_ = std::make_unique<Child>("cyclictest", argv_, log_);
    child_->start();
}

bool Cyclictest::running() { return child_ && child_->running(); }

CyclictestResult Cyclictest::stop(std::chrono::milliseconds wait, std::chrono::milliseconds grace) {
    if (!child_) throw std::runtime_error("cyclictest: not started");
    const auto until = std::chrono::steady_clock::now() + wait;
    while (child_->running() && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const bool ended_by_itself = !child_->running();
    const ExitStatus st = child_->stop(grace);
    // Ending on our SIGTERM is the normal way to stop it; ending on its own must be a clean exit.
    const bool ok = ended_by_itself ? st.ok() : (st.ok() || (!st.exited && st.signal == SIGTERM));
    auto failure = [&](const std::string& what) {
        return std::runtime_error("cyclictest " + what + " (" + st.text() + "; " + join_command(argv_) +
                                  "): " + child_->log_tail(10));
    };
    if (!ok) throw failure("failed");
    const std::string text = slurp(histfile_);
    if (text.empty()) throw failure("wrote no histogram to " + histfile_);
    try {
        return parse_cyclictest_histogram(text);
    } catch (const std::exception& e) {
        throw failure(e.what());
    }
}

}  // namespace vdc::hil
