// vdc-dump: decode vdcbus traffic live (libpcap) or from a pcap/pcapng file with the
// protocol library's decoders, print every message with physical values, or rebuild the
// cycles and report timing, loss and errors (--summary). Exit 0 ok, 2 bad input or usage.
#include <CLI/CLI.hpp>
#include <pcap/pcap.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>

#include "frame.hpp"
#include "output.hpp"
#include "summary.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

pcap_t* g_handle = nullptr;
void on_signal(int) {
    if (g_handle) pcap_breakloop(g_handle);
}

int fail(const std::string& msg) {
    spdlog::error("{}", msg);
    return 2;
}

bool parse_ethertype(const std::string& s, std::uint16_t& out) {
    try {
        std::size_t pos = 0;
        const unsigned long v = std::stoul(s, &pos, 0);
        if (pos != s.size() || v < 0x0600 || v > 0xFFFF) return false;
        out = static_cast<std::uint16_t>(v);
        return true;
    } catch (const std::exception&) {
        return false;
    }
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "vdc-dump: decode vdcbus frames (docs/protocol.md) live from an interface or from a pcap/pcapng file, "
        "with the protocol library's decoders. Prints one line (or block) per message with physical values and "
        "units, or one JSON object per line (--json); --summary rebuilds every cycle (A request -> A replies -> B "
        "-> C replies -> D, keyed by the cycle counter) and reports communication time, reply latencies, lost, "
        "duplicate, out-of-order and corrupt messages per module. Exit status: 0 ok, 2 bad input or usage. "
        "See docs/debugging.md."};
    std::string iface, rfile, wfile, robot, ethertype_text;
    long long count = -1;
    bool json = false, summary = false;
    auto* i_opt = app.add_option("-i,--interface", iface,
                                 "capture live on this interface (needs CAP_NET_RAW/root); BPF filter "
                                 "'ether proto <ethertype>'");
    auto* r_opt = app.add_option("-r,--read", rfile, "read a capture file (pcap or pcapng, Ethernet link type)");
    i_opt->excludes(r_opt);
    r_opt->excludes(i_opt);
    app.add_option("-w,--write", wfile, "also write every frame read or captured to this pcap file");
    app.add_option("-c,--count", count, "stop after this many frames")->check(CLI::PositiveNumber);
    app.add_flag("--json", json, "one JSON object per line per message; with --summary, one summary object");
    app.add_flag("--summary", summary, "rebuild the cycles and print timing and error statistics instead of messages");
    vdc::dump::CycleTracker::Deadlines deadlines;
    app.add_option("--a-deadline-us", deadlines.a_us,
                   "--summary: the master's A reply deadline after its wake-up, us (vdc-master --a-deadline x "
                   "period; 350 at 1 kHz by default). With it, A replies captured before a B that came later than "
                   "A request + this - margin are counted near_deadline: the master may have missed them. "
                   "Default 0: unknown")
        ->check(CLI::NonNegativeNumber);
    app.add_option("--c-deadline-us", deadlines.c_us,
                   "--summary: the master's C reply deadline after its wake-up, us (--c-deadline x period; 800 at "
                   "1 kHz by default)")
        ->check(CLI::NonNegativeNumber);
    app.add_option("--margin-us", deadlines.margin_us,
                   "--summary: the master's wake-up to A request latency allowed for near_deadline")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_option("--robot", robot,
                   "robot file whose protocol: section gives the compact16 full scales and EtherType "
                   "(default: the protocol's default scales, docs/protocol.md 4.2)");
    app.add_option("--ethertype", ethertype_text,
                   "EtherType of the bus (default 0x88B5, or the robot file's); used for the live BPF filter and "
                   "to pick vdc frames out of a file");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 2;
    }
    vdc::support::make_program_logger("vdc-dump");
    if (iface.empty() && rfile.empty()) return fail("give -i INTERFACE or -r FILE (see --help)");

    vdc::proto::ProtocolConfig cfg;
    if (!robot.empty()) {
        try {
            cfg = vdc::load_robot_file(robot).protocol;
        } catch (const std::exception& e) {
            return fail(std::string("--robot: ") + e.what());
        }
    }
    if (!ethertype_text.empty() && !parse_ethertype(ethertype_text, cfg.ethertype))
        return fail("--ethertype '" + ethertype_text + "': expected a number in 0x0600..0xFFFF");

    char errbuf[PCAP_ERRBUF_SIZE] = {};
    pcap_t* h = nullptr;
    const std::string source = iface.empty() ? rfile : iface;
    if (!rfile.empty()) {
        h = pcap_open_offline_with_tstamp_precision(rfile.c_str(), PCAP_TSTAMP_PRECISION_NANO, errbuf);
        if (!h) return fail(rfile + ": " + errbuf);
    } else {
        h = pcap_create(iface.c_str(), errbuf);
        if (!h) return fail(iface + ": " + errbuf);
        pcap_set_snaplen(h, 65535);
        pcap_set_promisc(h, 1);
        pcap_set_immediate_mode(h, 1);
        pcap_set_timeout(h, 100);
        pcap_set_tstamp_precision(h, PCAP_TSTAMP_PRECISION_NANO);  // falls back to us if unsupported
        const int rc = pcap_activate(h);
        if (rc < 0) {
            const std::string e = pcap_geterr(h);
            pcap_close(h);
            return fail(iface + ": " + e);
        }
    }
    const int dlt = pcap_datalink(h);
    if (dlt != DLT_EN10MB) {
        const char* name = pcap_datalink_val_to_name(dlt);
        pcap_close(h);
        return fail(source + ": link type " + std::to_string(dlt) + " (" + (name ? name : "?") +
                    ") is not Ethernet (DLT_EN10MB); vdcbus frames are raw Ethernet");
    }
    if (!iface.empty()) {
        char expr[64];
        std::snprintf(expr, sizeof expr, "ether proto 0x%04x", cfg.ethertype);
        bpf_program prog{};
        if (pcap_compile(h, &prog, expr, 1, PCAP_NETMASK_UNKNOWN) < 0 || pcap_setfilter(h, &prog) < 0) {
            const std::string e = pcap_geterr(h);
            pcap_close(h);
            return fail(iface + ": filter '" + expr + "': " + e);
        }
        pcap_freecode(&prog);
    }
    pcap_dumper_t* dumper = nullptr;
    if (!wfile.empty()) {
        dumper = pcap_dump_open(h, wfile.c_str());
        if (!dumper) {
            const std::string e = pcap_geterr(h);
            pcap_close(h);
            return fail(wfile + ": " + e);
        }
    }
    const bool nano = pcap_get_tstamp_precision(h) == PCAP_TSTAMP_PRECISION_NANO;
    g_handle = h;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    vdc::dump::CycleTracker tracker(deadlines);
    int rc = 0;
    long long n = 0;
    while (count < 0 || n < count) {
        pcap_pkthdr* hdr = nullptr;
        const u_char* data = nullptr;
        const int r = pcap_next_ex(h, &hdr, &data);
        if (r == 0) continue;  // live timeout
        if (r == PCAP_ERROR_BREAK) break;  // end of file or a signal
        if (r < 0) {
            // A damaged file (e.g. "truncated dump file"): report what was read, then fail.
            spdlog::error("{}: after {} frames: {}", source, n, pcap_geterr(h));
            rc = 2;
            break;
        }
        ++n;
        if (dumper) pcap_dump(reinterpret_cast<u_char*>(dumper), hdr, data);
        const std::int64_t ts = static_cast<std::int64_t>(hdr->ts.tv_sec) * 1000000000 +
                                static_cast<std::int64_t>(hdr->ts.tv_usec) * (nano ? 1 : 1000);
        const auto f = vdc::dump::decode_frame({data, hdr->caplen}, hdr->len, ts, cfg.ethertype, cfg.scales);
        if (summary) {
            tracker.add(f);
        } else if (json) {
            if (f.is_vdc || !f.ethernet_ok) std::cout << vdc::support::json_line(vdc::dump::frame_json(f)) << '\n';
        } else {
            std::cout << vdc::dump::frame_text(f) << '\n';
        }
        if (!iface.empty()) std::cout.flush();
    }
    g_handle = nullptr;
    if (dumper) pcap_dump_close(dumper);
    pcap_close(h);
    if (summary) {
        const auto s = tracker.finish();
        std::cout.flush();
        if (json) {
            try {
                vdc::support::write_json(vdc::dump::summary_json(s), "-");
            } catch (const std::exception& e) {
                return fail(e.what());
            }
        } else {
            std::cout << vdc::dump::summary_text(s);
        }
    }
    std::cout.flush();
    return rc;
}
