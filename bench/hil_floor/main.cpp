// bench_hil_floor: the floor of the HIL bus. Builds a bus of its own (vdc-hil's Topology: one
// namespace per module and one for the master, veth pairs to a bridge of its own), then runs
// measure_floor (tools/vdc_hil/src/floor.hpp): with no control work, one group request
// answered by every module, and the four exchanges A-D timed as vdc-master's comm_us,
// interleaved cycle by cycle. Prints both and their ratio: what the OS and the bridge alone
// cost, so a HIL report can state comm_us as a ratio to it. Needs root. The bus is torn down
// on every way out, Ctrl-C included (docs/benchmarks.md).
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "debris.hpp"
#include "floor.hpp"
#include "process.hpp"
#include "topology.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using vdc::hil::FloorResult;
using vdc::hil::FloorStats;

constexpr const char* kName = "bench_hil_floor";
// Above this share of lost replies the percentiles measure the deadlines, not the bus.
constexpr double kMaxLostShare = 0.10;

std::atomic<int> g_signal{0};
void on_signal(int sig) { g_signal.store(sig); }

void fail(const std::string& what) { spdlog::error("{}", what); }

// Topology::teardown, checked: whatever it could not remove (an `ip` it ran was killed by the
// terminal's Ctrl-C, which reaches our whole process group) is found again by the naming
// scheme, namespaces, links and our marked bridge, and removed once more. Returns what is
// still left; empty when clean.
std::string tear_down(std::unique_ptr<vdc::hil::Topology>& topo, pid_t owner) {
    if (topo) {
        topo->teardown();
        topo.reset();
    }
    vdc::hil::Leftovers left = vdc::hil::scan_leftovers(owner);
    if (left.empty()) return {};
    for (const auto& ns : left.namespaces) vdc::hil::run_command({"ip", "netns", "del", ns});
    for (const auto& l : left.links)
        if (fs::exists("/sys/class/net/" + l)) vdc::hil::run_command({"ip", "link", "del", l});
    for (const auto& b : left.bridges) vdc::hil::run_command({"ip", "link", "del", b});
    left = vdc::hil::scan_leftovers(owner);
    return left.empty() ? std::string{} : left.describe();
}

json stats_json(const FloorStats& s) {
    return {{"p50_us", s.p50_us}, {"p99_us", s.p99_us}, {"max_us", s.max_us}, {"cycles", s.cycles},
            {"lost_replies", s.lost_replies}};
}

double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> v;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);)
        if (!l.empty()) v.push_back(l);
    return v;
}

}  // namespace

int main(int argc, char** argv) {
    std::size_t modules = 12, cycles = 2000;
    double rate_hz = 1000.0;
    unsigned spin_us = 0;
    std::string json_out, bridge = "vdcflr0";
    CLI::App app{
        "bench_hil_floor: the floor of the HIL bus, what the OS and the bridge alone cost for one control\n"
        "cycle's messages with no control work. Builds its own bus (namespaces, veth, a bridge), runs, per\n"
        "cycle and interleaved, one group request answered by every module (one_to_n) and the exchanges\n"
        "A, B, C, D timed as vdc-master's comm_us (four_exchanges), with the real compact16 frame sizes,\n"
        "prints both and four_exchanges.p50 / one_to_n.p50, and tears the bus down. Needs root.\n"
        "See docs/benchmarks.md."};
    app.add_option("--modules", modules, "Modules on the bus")->check(CLI::Range(1, 64))->capture_default_str();
    app.add_option("--rate", rate_hz, "Cycle rate in Hz")->check(CLI::Range(10.0, 10000.0))->capture_default_str();
    app.add_option("--cycles", cycles, "Measured cycles of each pattern (the run takes 2 x cycles periods)")
        ->check(CLI::Range(std::size_t{1}, std::size_t{10'000'000}))
        ->capture_default_str();
    app.add_option("--module-spin-us", spin_us,
                   "The module side polls its sockets this long after a burst before sleeping, as the module "
                   "host's --spin-us (vdc-hil's default host polls 600)")
        ->check(CLI::Range(0u, 100000u))
        ->capture_default_str();
    app.add_option("--json", json_out, "Write the results as JSON to FILE; '-' prints them instead of the table");
    app.add_option("--bridge", bridge, "The bridge's name (not vdc-hil's vdcbr0, so both can run)")
        ->check([](const std::string& s) { return s.empty() || s.size() > 15 ? "1 to 15 characters" : ""; })
        ->capture_default_str();
    vdc::support::add_version_flag(app, kName);
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    vdc::support::make_program_logger(kName);

    if (::geteuid() != 0) {
        fail("needs root (network namespaces, veth pairs, a bridge, SCHED_FIFO): run it as root");
        return 1;
    }
    if (fs::exists("/sys/class/net/" + bridge)) {
        fail("--bridge " + bridge + ": a link of that name exists (another run's, or left by a killed one: " +
             "`ip link del " + bridge + "`); give another --bridge NAME");
        return 2;
    }
    vdc::support::on_stop_signals(on_signal);
    ::signal(SIGPIPE, SIG_IGN);

    const pid_t owner = ::getpid();
    std::unique_ptr<vdc::hil::Topology> topo;
    FloorResult r;
    int rc = 0;
    try {
        topo = std::make_unique<vdc::hil::Topology>(owner, bridge, static_cast<int>(modules));
        if (g_signal.load() == 0) {
            vdc::hil::FloorOptions o;
            o.master_netns = topo->master_ns();
            for (std::size_t k = 1; k <= modules; ++k) o.module_netns.push_back(topo->module_ns(static_cast<int>(k)));
            o.rate_hz = rate_hz;
            o.cycles = cycles;
            o.module_spin_ns = std::int64_t{spin_us} * 1000;
            o.interrupt = &g_signal;
            r = vdc::hil::measure_floor(o);
        }
    } catch (const std::exception& e) {
        if (g_signal.load() == 0) fail(e.what());
        rc = 1;
    }
    if (const std::string left = tear_down(topo, owner); !left.empty()) {
        fail("teardown left " + left);
        rc = 1;
    }
    if (const int sig = g_signal.load(); sig != 0) {
        fail(std::string("interrupted by signal ") + std::to_string(sig) + " (" + ::strsignal(sig) +
             "); the bus is torn down");
        return 128 + sig;
    }
    if (rc != 0) return rc;

    for (const std::string& w : lines(r.realtime_warnings))
        spdlog::warn("{} (running on without it)", w);
    const double ratio_p50 = ratio(r.four_exchanges.p50_us, r.one_to_n.p50_us);
    const double ratio_p99 = ratio(r.four_exchanges.p99_us, r.one_to_n.p99_us);
    const json j = {
        {"benchmark", "hil_floor"},
        {"version", vdc::support::version()},
        {"modules", modules},
        {"rate_hz", rate_hz},
        {"cycles_per_pattern", cycles},
        {"bridge", bridge},
        {"profile", vdc::proto::to_string(vdc::proto::Profile::compact16)},
        {"payload_bytes",
         {{"a_request", r.payload.a_request}, {"a_reply", r.payload.a_reply}, {"b", r.payload.b},
          {"c_reply", r.payload.c_reply}, {"d", r.payload.d}}},
        {"one_to_n", stats_json(r.one_to_n)},
        {"four_exchanges", stats_json(r.four_exchanges)},
        {"ratio_p50", ratio_p50},
        {"ratio_p99", ratio_p99},
        {"send_errors", r.send_errors},
        {"realtime_warnings", lines(r.realtime_warnings)},
    };
    if (json_out == "-") {
        vdc::support::write_json(j, "-");
    } else {
        std::printf("HIL floor: %zu modules, %.0f Hz, %zu cycles of each pattern (interleaved), bridge %s\n"
                    "payload bytes (compact16, as on the HIL bus): A request %zu, A reply %zu, B %zu, C reply %zu, "
                    "D %zu\n",
                    modules, rate_hz, cycles, bridge.c_str(), r.payload.a_request, r.payload.a_reply, r.payload.b,
                    r.payload.c_reply, r.payload.d);
        std::printf("%-16s %8s %6s %9s %9s %9s\n", "pattern", "cycles", "lost", "p50_us", "p99_us", "max_us");
        for (const auto& [name, s] : {std::pair{"one_to_n", r.one_to_n}, std::pair{"four_exchanges", r.four_exchanges}})
            std::printf("%-16s %8llu %6llu %9.1f %9.1f %9.1f\n", name, static_cast<unsigned long long>(s.cycles),
                        static_cast<unsigned long long>(s.lost_replies), s.p50_us, s.p99_us, s.max_us);
        std::printf("ratio four_exchanges / one_to_n: p50 %.2f, p99 %.2f\n", ratio_p50, ratio_p99);
        if (!json_out.empty()) {
            try {
                vdc::support::write_json(j, json_out);
            } catch (const std::exception& e) {
                fail(e.what());
                return 1;
            }
        }
    }
    const double n = static_cast<double>(modules);
    const double lost_one = ratio(static_cast<double>(r.one_to_n.lost_replies), n * r.one_to_n.cycles);
    const double lost_four = ratio(static_cast<double>(r.four_exchanges.lost_replies), 2 * n * r.four_exchanges.cycles);
    if (lost_one > kMaxLostShare || lost_four > kMaxLostShare) {
        char msg[200];
        std::snprintf(msg, sizeof msg,
                      "lost %.1f %% (one_to_n) and %.1f %% (four_exchanges) of the replies, more than %.0f %%: "
                      "these are not floor figures",
                      lost_one * 100, lost_four * 100, kMaxLostShare * 100);
        fail(msg);
        return 1;
    }
    return 0;
}
