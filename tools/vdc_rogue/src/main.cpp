// vdc-rogue: a station without the bus key on a vdcbus Ethernet segment, for tests. It listens
// to the master's group frames, records them, and attacks the arm as a station on the switch
// could: garbage, bad CRCs, D frames spoofed with the master's MAC, replayed D frames, A replies
// forged with a module's MAC, and frames of an earlier run; or floods it with garbage and with
// frames of a foreign master at up to 1M frames a second (docs/hil.md, "A rogue station").
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "packet_socket.hpp"
#include "rogue.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

std::atomic<int> g_stop{0};
void on_signal(int sig) { g_stop.store(sig); }

// "K=aa:bb:cc:dd:ee:ff"; throws std::invalid_argument.
std::pair<int, vdc::proto::MacAddress> parse_module_mac(const std::string& s) {
    const auto eq = s.find('=');
    unsigned b[6];
    char tail = 0;
    int k = 0;
    try {
        k = eq == std::string::npos ? 0 : std::stoi(s.substr(0, eq));
    } catch (const std::exception&) {
        k = 0;
    }
    if (k < 1 || k > 254 ||
        std::sscanf(s.c_str() + eq + 1, "%2x:%2x:%2x:%2x:%2x:%2x%c", &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &tail) != 6)
        throw std::invalid_argument("--module-mac " + s + ": expected K=aa:bb:cc:dd:ee:ff with K in 1..254");
    vdc::proto::MacAddress m{};
    for (int i = 0; i < 6; ++i) m[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(b[i]);
    return {k, m};
}

}  // namespace

int main(int argc, char** argv) {
    vdc::rogue::RogueOptions o;
    std::string attacks = "all", json_file, ethertype = "0x88b5";
    std::vector<std::string> module_macs;
    bool replay_verbatim = false;
    CLI::App app{
        "vdc-rogue: a station without the bus key on a vdcbus Ethernet segment, for tests (docs/hil.md, \"A rogue\n"
        "station\"). It listens until the master cycles (its A requests, B and D go to the group MAC, so any port\n"
        "sees them: they give away its MAC, the session, the cycle, the module count), records the master's D\n"
        "frames for --start-after seconds, then attacks for --duration seconds, each attack --rate times a second:\n"
        "  garbage            random bytes with the EtherType, to the group and to the master\n"
        "  bad_crc            a well-formed D with a wrong CRC, to the group and to the master\n"
        "  spoof_d            right after the master's B: a D for every module with the master's MAC, session and\n"
        "                     cycle, --torque, no tag\n"
        "  spoof_d_wrong_key  the same with a tag made with a random key (the bus key's id)\n"
        "  replay_d           a D recorded in the first --start-after seconds, sent again verbatim\n"
        "  forge_a            right after the A request: module --target-module's A reply, from its MAC (--module-mac,\n"
        "                     or learnt from a reply seen) to the master's, --position, no tag\n"
        "  forge_a_wrong_key  the same with a tag made with a random key\n"
        "  previous_session   the master's frames of an earlier run (--replay FILE), with the current master's MAC\n"
        "Floods, in the same window, --flood-rate frames a second each from a thread of their own (batches of\n"
        "--flood-batch frames in one sendmmsg, each batch on its due time on CLOCK_MONOTONIC); not in 'all':\n"
        "  flood_garbage      random bytes (46-200) with the EtherType, every other frame to the group, the rest\n"
        "                     to the master\n"
        "  flood_foreign      well-formed frames with a right CRC that are not this run's, in turn: the master's\n"
        "                     latest A request verbatim; B and D (--torque) with the master's MAC and cycle and\n"
        "                     another session id; A request (next cycle), B and D of the session from the rogue's\n"
        "                     own MAC (a second master on the wire)\n"
        "The report gives per flood frames sent, send errors (frames the kernel refused), batches, behind_batches,\n"
        "active_s and achieved_fps.\n"
        "Needs CAP_NET_RAW. Exit 0 when the attacks ran, 1 when no master was seen or the interface failed, 2 on a\n"
        "bad command line."};
    vdc::support::add_version_flag(app, "vdc-rogue");
    app.add_option("--interface,-i", o.interface, "The interface on the bus (e.g. vdcbus0 in vdc-hil's rogue namespace)")
        ->required();
    app.add_option("--attack", attacks,
                   "Comma-separated attacks, 'all' (every attack but the floods; previous_session only with "
                   "--replay) or 'none' (listen and --record only)")
        ->capture_default_str();
    app.add_option("--start-after", o.start_after_s,
                   "Seconds from the first A request seen to the first attack (the D frames of this window are what "
                   "replay_d sends)")
        ->check(CLI::Range(0.0, 3600.0))
        ->capture_default_str();
    app.add_option("--duration", o.duration_s, "Seconds of attacks; then vdc-rogue writes its report and exits")
        ->check(CLI::Range(0.0, 3600.0))
        ->capture_default_str();
    app.add_option("--rate", o.rate_hz, "Shots a second of each attack (a garbage or bad_crc shot is 2 frames)")
        ->check(CLI::Range(0.1, 1000.0))
        ->capture_default_str();
    app.add_option("--flood-rate", o.flood_rate_fps, "Frames a second of each flood (flood_garbage, flood_foreign)")
        ->check(CLI::Range(1.0, 1e6))
        ->capture_default_str();
    app.add_option("--flood-batch", o.flood_batch, "Frames a flood sends in one sendmmsg, then sleeps to the next batch's time")
        ->check(CLI::Range(1, 1024))
        ->capture_default_str();
    app.add_option("--torque", o.torque_nm, "The spoofed D's value for every module, N·m")
        ->check(CLI::Range(-1e4, 1e4))
        ->capture_default_str();
    app.add_option("--position", o.position_rad, "The forged A reply's joint position, rad")
        ->check(CLI::Range(-100.0, 100.0))
        ->capture_default_str();
    app.add_option("--target-module", o.target_module, "The module address (chain position) whose A reply is forged")
        ->check(CLI::Range(1, 254))
        ->capture_default_str();
    app.add_option("--module-mac", module_macs,
                   "K=MAC: module K's station (repeatable, or a comma list); otherwise learnt from a reply seen")
        ->delimiter(',');
    app.add_option("--record", o.record_file, "Write every frame of the EtherType seen to this pcap file");
    app.add_option("--replay", o.replay_file,
                   "A pcap of an earlier run (vdc-rogue --record, or tcpdump -w of the bridge): its master's A "
                   "requests, B and D are what previous_session sends")
        ->check(CLI::ExistingFile);
    app.add_flag("--replay-verbatim", replay_verbatim,
                 "previous_session frames keep their recorded source MAC (default: the current master's)");
    app.add_option("--ethertype", ethertype, "The bus's EtherType")->capture_default_str();
    app.add_option("--wait", o.wait_s, "Give up (exit 1) when no master cycles within this many seconds")
        ->check(CLI::Range(0.1, 3600.0))
        ->capture_default_str();
    app.add_option("--seed", o.seed, "Seed of the random bytes and keys (0: a random seed)")->capture_default_str();
    app.add_option("--priority", o.priority, "SCHED_FIFO priority (0: SCHED_OTHER)")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--cpu", o.cpu, "Pin to this CPU (-1: none)")->check(CLI::Range(-1, 1023))->capture_default_str();
    app.add_option("--json", json_file, "Write the report here ('-': stdout): what was learnt and sent, per attack");
    try {
        if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
        o.replay_as_master = !replay_verbatim;
        o.attacks = vdc::rogue::parse_attack_list(attacks, !o.replay_file.empty());
        for (const auto& m : module_macs) o.module_macs.insert(parse_module_mac(m));
        std::size_t used = 0;
        const unsigned long et = std::stoul(ethertype, &used, 0);
        if (used != ethertype.size() || et < 0x0600 || et > 0xFFFF)
            throw std::invalid_argument("--ethertype " + ethertype + ": expected 0x0600..0xffff");
        o.protocol.ethertype = static_cast<std::uint16_t>(et);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    } catch (const std::exception& e) {
        std::cerr << "vdc-rogue: error: " << e.what() << "\n";
        return 2;
    }
    vdc::support::make_program_logger("vdc-rogue");
    vdc::support::on_stop_signals(on_signal);

    nlohmann::ordered_json report;
    int code = 0;
    try {
        report = vdc::rogue::run_rogue(o, g_stop);
        code = report["exit_code"].get<int>();
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        report = {{"program", "vdc-rogue"}, {"interface", o.interface}, {"exit_code", 1}, {"error", e.what()}};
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
    const auto& a = report.contains("attacks") ? report["attacks"] : nlohmann::ordered_json::object();
    for (const auto& [name, c] : a.items()) {
        if (c.contains("achieved_fps"))
            spdlog::info("{}: {} frames sent, {} refused, {:.0f} frames/s over {:.3f} s", name,
                         c["sent"].get<std::uint64_t>(), c["send_errors"].get<std::uint64_t>(),
                         c["achieved_fps"].get<double>(), c["active_s"].get<double>());
        else
            spdlog::info("{}: {} frames sent", name, c["sent"].get<std::uint64_t>());
    }
    return code;
}
