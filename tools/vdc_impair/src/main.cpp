// vdc-impair: a userspace impairment forwarder between two interfaces. Every frame received on
// --a is sent on --b and the other way round, after the impairments of its direction's SPEC
// (drop, delay, jitter, dup, reorder, corrupt), reproducibly for a --seed. vdc-hil --impair puts
// it between a station's veth and the bridge (docs/hil.md, "Impairing the bus").
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <iostream>
#include <string>

#include "forwarder.hpp"
#include "spec.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

std::atomic<int> g_stop{0};
void on_signal(int sig) { g_stop.store(sig); }

}  // namespace

int main(int argc, char** argv) {
    vdc::impair::ForwarderOptions o;
    std::string both, a_to_b, b_to_a, json_file;
    CLI::App app{
        "vdc-impair: a userspace impairment forwarder between two interfaces (AF_PACKET, every EtherType). Every\n"
        "frame received on --a is sent on --b and every frame received on --b on --a, after the impairments of\n"
        "its direction: --spec for both, --a-to-b / --b-to-a for one (they replace --spec there). Without any\n"
        "SPEC the frames pass unchanged (the forwarder's own latency, release_lateness_us in the report).\n"
        "Frames wait for their release time in a queue of --queue frames per direction (a full queue drops\n"
        "and counts). The draws come from std::mt19937_64, one sequence per direction from --seed, six per\n"
        "frame whatever happens to it: the same seed and the same frames give the same pattern.\n"
        "Needs CAP_NET_RAW. Ends on SIGINT/SIGTERM (or after --duration) and writes --json: per direction the\n"
        "counters received, forwarded, dropped, duplicated, reordered, corrupted, delayed, queue_full,\n"
        "send_errors, oversize. Exit 0; 1 when an interface fails; 2 on a bad command line.\n\n" +
        vdc::impair::spec_grammar()};
    vdc::support::add_version_flag(app, "vdc-impair");
    app.add_option("--a", o.a, "The first interface")->required();
    app.add_option("--b", o.b, "The second interface")->required();
    app.add_option("--spec", both, "SPEC of both directions (grammar below)");
    app.add_option("--a-to-b", a_to_b, "SPEC of the frames received on --a (sent on --b)");
    app.add_option("--b-to-a", b_to_a, "SPEC of the frames received on --b (sent on --a)");
    app.add_option("--seed", o.seed, "Seed of the draws (a->b and b->a each a sequence of their own)")
        ->capture_default_str();
    app.add_option("--queue", o.queue, "Frames in flight per direction (delayed, held back, copies)")
        ->check(CLI::Range(std::size_t{1}, std::size_t{65536}))
        ->capture_default_str();
    app.add_option("--priority", o.priority, "SCHED_FIFO priority (0: SCHED_OTHER)")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--cpu", o.cpu, "Pin to this CPU (-1: none)")->check(CLI::Range(-1, 1023))->capture_default_str();
    app.add_option("--duration", o.duration_s, "Stop after this many seconds (0: until SIGINT/SIGTERM)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();
    app.add_option("--json", json_file, "Write the report here at exit ('-': stdout)");
    try {
        if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
        if (!both.empty()) o.a_to_b = o.b_to_a = vdc::impair::parse_spec(both);
        if (!a_to_b.empty()) o.a_to_b = vdc::impair::parse_spec(a_to_b);
        if (!b_to_a.empty()) o.b_to_a = vdc::impair::parse_spec(b_to_a);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    } catch (const vdc::impair::SpecError& e) {
        std::cerr << "vdc-impair: error: SPEC " << e.what() << "\n";
        return 2;
    }
    vdc::support::make_program_logger("vdc-impair");
    vdc::support::on_stop_signals(on_signal);

    nlohmann::ordered_json report;
    int code = 0;
    try {
        report = vdc::impair::run_forwarder(o, g_stop);
        code = report["exit_code"].get<int>();
        if (code != 0) spdlog::error("{}", report["ended"].get<std::string>());
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        report = {{"program", "vdc-impair"}, {"a", o.a}, {"b", o.b}, {"exit_code", 1}, {"error", e.what()}};
        code = 1;
    }
    if (!json_file.empty()) {
        try {
            vdc::support::write_json(report, json_file);
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            return 1;
        }
    }
    if (report.contains("a_to_b"))
        for (const char* d : {"a_to_b", "b_to_a"}) {
            const auto& c = report[d]["counters"];
            spdlog::info("{} -> {}: received {}, forwarded {}, dropped {}, duplicated {}, reordered {}, corrupted {}, "
                         "delayed {}, queue_full {}",
                         report[d]["from"].get<std::string>(), report[d]["to"].get<std::string>(),
                         c["received"].get<std::uint64_t>(), c["forwarded"].get<std::uint64_t>(),
                         c["dropped"].get<std::uint64_t>(), c["duplicated"].get<std::uint64_t>(),
                         c["reordered"].get<std::uint64_t>(), c["corrupted"].get<std::uint64_t>(),
                         c["delayed"].get<std::uint64_t>(), c["queue_full"].get<std::uint64_t>());
        }
    return code;
}
