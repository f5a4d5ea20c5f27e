// vdc-dump: decode vdcbus traffic live (libpcap) or from a pcap/pcapng file or a candump log
// with the protocol library's decoders, print every message with physical values, or rebuild
// the cycles and report timing, loss and errors (--summary). The link layer (Ethernet, or CAN
// with segment reassembly) is a thin edge; every message then takes the same path: its keyed
// tag judged (tag_check.hpp, with --auth-key), then printed or counted.
// Exit 0 ok, 2 bad input or usage.
#include <CLI/CLI.hpp>
#include <pcap/pcap.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <vector>
#include <string>

#include "ethertype_option.hpp"
#include "can_link.hpp"
#include "candump.hpp"
#include "display_filter.hpp"
#include "frame.hpp"
#include "output.hpp"
#include "summary.hpp"
#include "tag_check.hpp"
#include "time_format.hpp"
#include "type_names.hpp"
#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/support/command_line.hpp"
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

// What the capture's link type makes of a record.
enum class Source { ethernet, can };

struct LinkChoice {
    Source source = Source::ethernet;
    vdc::dump::CanLinkType can = vdc::dump::CanLinkType::socketcan;
};

bool choose_link(int dlt, LinkChoice& out) {
    switch (dlt) {
        case DLT_EN10MB: out = {Source::ethernet, {}}; return true;
        case vdc::dump::kDltCanSocketcan: out = {Source::can, vdc::dump::CanLinkType::socketcan}; return true;
        case vdc::dump::kDltLinuxSll: out = {Source::can, vdc::dump::CanLinkType::sll}; return true;
        case vdc::dump::kDltLinuxSll2: out = {Source::can, vdc::dump::CanLinkType::sll2}; return true;
        default: return false;
    }
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "vdc-dump: decode vdcbus messages (docs/protocol.md) live from an interface, from a pcap/pcapng file or "
        "from a candump log, with the protocol library's decoders. Ethernet (EtherType 0x88B5) and CAN / CAN FD "
        "(SocketCAN; the link type is read from the capture: DLT_CAN_SOCKETCAN, or DLT_LINUX_SLL/SLL2 as "
        "'tcpdump -i any' writes) are both understood; CAN segments are reassembled per identifier and a message "
        "on an identifier that is not its own is reported (identity mismatch). Prints one line (or block) per "
        "message with physical values and units, or one JSON object per line (--json); --summary rebuilds every "
        "cycle (A request -> A replies -> B -> C replies -> D, keyed by the cycle counter) and reports "
        "communication time, reply latencies, lost, duplicate, out-of-order and corrupt messages per module, and "
        "on CAN segment errors and identity mismatches. Keyed tags (docs/protocol.md 3.6-3.7): every tagged message "
        "shows its key id, nonce and role; with --auth-key the bus key checks them, following the sessions of the "
        "capture (CONFIGURE and its acceptance give the session keys), and each says ok, bad, no key or untagged. "
        "Exit status: 0 ok, 2 bad input or usage. See docs/debugging.md."};
    vdc::support::add_version_flag(app, "vdc-dump");
    std::string iface, rfile, cfile, wfile, robot, ethertype_text, json_out, key_file;
    long long count = -1;
    bool summary = false;
    auto* i_opt = app.add_option("-i,--interface", iface,
                                 "capture live on this interface (needs CAP_NET_RAW/root): Ethernet with the BPF "
                                 "filter 'ether proto <ethertype>', or a SocketCAN interface (can0, vcan0; no filter)");
    auto* r_opt = app.add_option("-r,--read", rfile,
                                 "read a capture file (pcap or pcapng; Ethernet, DLT_CAN_SOCKETCAN, or DLT_LINUX_SLL/"
                                 "SLL2 with CAN frames)");
    auto* c_opt = app.add_option("--candump", cfile,
                                 "read a candump log (can-utils 'candump -l' file or 'candump -L' output: "
                                 "'(SECONDS.MICROS) IF ID#DATA', CAN FD 'ID##FDATA')");
    i_opt->excludes(r_opt, c_opt);
    r_opt->excludes(i_opt, c_opt);
    c_opt->excludes(i_opt, r_opt);
    app.add_option("-w,--write", wfile,
                   "also write every frame read or captured to this pcap file (a candump log is written as "
                   "DLT_CAN_SOCKETCAN)");
    app.add_option("-c,--count", count, "stop after this many frames")->check(CLI::PositiveNumber);
    auto* json_opt = app.add_option("--json", json_out,
                                    "JSON instead of text, to FILE or '-' (stdout, also when no FILE is given): one "
                                    "object per line per message; with --summary, one summary object")
                         ->expected(0, 1)
                         ->default_str("-");
    app.add_option("--auth-key", key_file,
                   "the bus key file (YAML key_id/key, mode 0600, as vdc-master --auth-key): check every keyed tag "
                   "with the key its role calls for, the session keys derived from the CONFIGUREs and their "
                   "acceptances in the capture. Each message then says: tag ok; tag bad (forged, altered, another "
                   "sender's, an earlier session's, or another key); tag no key (session-keyed, and its session's "
                   "CONFIGURE is not in the capture); untagged. --summary counts them. Without it a tag is shown "
                   "with its key id, nonce and role as unchecked");
    auto* summary_opt =
        app.add_flag("--summary", summary, "rebuild the cycles and print timing and error statistics instead of messages");
    std::string type_list, time_text = "epoch";
    std::vector<unsigned> addresses;
    auto* type_opt = app.add_option("--type", type_list,
                                    "show only these message types: a comma-separated list of " +
                                        vdc::dump::type_option_names() +
                                        " (master: the types the master sends, module: those a module sends)");
    auto* address_opt =
        app.add_option("--address", addresses,
                       "show only messages that concern these modules (comma-separated or repeated, 0-255): the "
                       "header address (a master message's destination, a module message's sender) or, in "
                       "A_REQUEST/B/D, a package for the module (only those packages are printed)")
            ->delimiter(',')
            ->check(CLI::Range(0u, 255u));
    type_opt->excludes(summary_opt);
    address_opt->excludes(summary_opt);
    app.add_option("--time", time_text,
                   "time stamp of each text line, as tcpdump's -t family: none (-t), epoch (seconds since the epoch, "
                   "-tt), absolute (UTC date and time, -tttt), delta (since the previous line, -ttt), relative (since "
                   "the first record, -ttttt). JSON's \"ts\" is always epoch")
        ->check(CLI::IsMember({"none", "epoch", "absolute", "delta", "relative"}))
        ->capture_default_str();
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
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    vdc::support::make_program_logger("vdc-dump");
    const bool json = json_opt->count() > 0;
    vdc::dump::DisplayFilter filter;
    if (type_opt->count()) {
        try {
            filter.types = vdc::dump::parse_type_list(type_list);
        } catch (const std::exception& e) {
            return fail(std::string("--type: ") + e.what());
        }
    }
    for (const unsigned a : addresses) filter.addresses.insert(static_cast<std::uint8_t>(a));
    vdc::dump::TimeFormat times(*vdc::dump::parse_time_mode(time_text));
    if (iface.empty() && rfile.empty() && cfile.empty()) return fail("give -i INTERFACE, -r FILE or --candump LOG (see --help)");

    vdc::proto::ProtocolConfig cfg;
    if (!robot.empty()) {
        try {
            cfg = vdc::load_robot_file(robot).protocol;
        } catch (const std::exception& e) {
            return fail(std::string("--robot: ") + e.what());
        }
    }
    if (!ethertype_text.empty() && !vdc::dump::parse_ethertype(ethertype_text, cfg.ethertype))
        return fail("--ethertype '" + ethertype_text + "': expected a number in 0x0600..0xFFFF");
    vdc::dump::TagChecker tags;
    if (!key_file.empty()) {
        try {
            tags = vdc::dump::TagChecker(vdc::load_bus_key(key_file));
        } catch (const std::exception& e) {
            return fail(std::string("--auth-key: ") + e.what());
        }
    }
    // Per-message JSON goes to --json FILE (or stdout); text always to stdout.
    std::ofstream json_file;
    if (json && json_out != "-" && !summary) {
        json_file.open(json_out);
        if (!json_file) return fail("--json " + json_out + ": cannot create the file");
    }
    std::ostream& jout = json_file.is_open() ? static_cast<std::ostream&>(json_file) : std::cout;

    char errbuf[PCAP_ERRBUF_SIZE] = {};
    pcap_t* h = nullptr;
    LinkChoice link{Source::can, vdc::dump::CanLinkType::socketcan};
    std::unique_ptr<vdc::dump::CandumpReader> log;
    const std::string source = !iface.empty() ? iface : !rfile.empty() ? rfile : cfile;
    if (!cfile.empty()) {
        log = std::make_unique<vdc::dump::CandumpReader>(cfile);
        if (!log->ok()) return fail(log->error());
        // For -w only: the log's frames go out as SocketCAN records.
        h = pcap_open_dead_with_tstamp_precision(vdc::dump::kDltCanSocketcan, 65535, PCAP_TSTAMP_PRECISION_NANO);
        if (!h) return fail("pcap_open_dead failed");
    } else if (!rfile.empty()) {
        h = pcap_open_offline_with_tstamp_precision(rfile.c_str(), PCAP_TSTAMP_PRECISION_NANO, errbuf);
        if (!h) return fail(rfile + ": " + errbuf);
    } else {
        auto open_live = [&](int snaplen) -> pcap_t* {
            pcap_t* p = pcap_create(iface.c_str(), errbuf);
            if (!p) return nullptr;
            pcap_set_snaplen(p, snaplen);
            pcap_set_promisc(p, 1);
            pcap_set_immediate_mode(p, 1);
            pcap_set_timeout(p, 100);
            pcap_set_tstamp_precision(p, PCAP_TSTAMP_PRECISION_NANO);  // falls back to us if unsupported
            if (pcap_activate(p) < 0) {
                std::snprintf(errbuf, sizeof errbuf, "%s", pcap_geterr(p));
                pcap_close(p);
                return nullptr;
            }
            return p;
        };
        h = open_live(65535);
        if (!h) return fail(iface + ": " + errbuf);
        // A SocketCAN record is at most 72 bytes. In immediate mode libpcap's ring has one slot
        // per snaplen-sized frame, so 65535 leaves room for only a few dozen frames: a burst of
        // CAN frames (every segment is one) would be dropped while we print. Reopen smaller.
        if (pcap_datalink(h) == vdc::dump::kDltCanSocketcan) {
            pcap_close(h);
            h = open_live(256);
            if (!h) return fail(iface + ": " + errbuf);
        }
    }
    if (!log) {
        const int dlt = pcap_datalink(h);
        if (!choose_link(dlt, link)) {
            const char* name = pcap_datalink_val_to_name(dlt);
            pcap_close(h);
            return fail(source + ": link type " + std::to_string(dlt) + " (" + (name ? name : "?") +
                        ") is not Ethernet (DLT_EN10MB) nor CAN (DLT_CAN_SOCKETCAN, DLT_LINUX_SLL, DLT_LINUX_SLL2); "
                        "vdcbus frames are raw Ethernet or SocketCAN");
        }
    }
    // Live Ethernet: only the bus's EtherType. SocketCAN and the "any" device get no filter: an
    // Ethernet filter does not apply there, and the CAN edge tells vdc identifiers from others.
    if (!iface.empty() && link.source == Source::ethernet) {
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
    if (!log) g_handle = h;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    vdc::dump::CycleTracker tracker(deadlines);
    vdc::dump::CanMessageStream can_stream(cfg.scales);
    std::vector<vdc::dump::DecodedFrame> events;
    // Every event of either link goes the same way: its tag judged, then into the summary, or printed.
    auto emit = [&](vdc::dump::DecodedFrame& f) {
        tags.check(f);
        if (summary) {
            tracker.add(f);
        } else if (!filter.keep(f)) {
            return;
        } else if (json) {
            // Other EtherTypes and other CAN frames are left out of JSON (shown in text).
            const bool other = f.link == vdc::dump::Link::can ? f.can.event == vdc::dump::CanEvent::not_vdc
                                                              : (f.ethernet_ok && !f.is_vdc);
            if (!other) jout << vdc::support::json_line(vdc::dump::frame_json(f)) << '\n';
        } else {
            std::cout << vdc::dump::frame_text(f, times.stamp(f.timestamp_ns)) << '\n';
        }
    };
    auto take_can = [&](const vdc::dump::CanRecord& r) {
        events.clear();
        can_stream.push(r, events);
        for (auto& f : events) emit(f);
    };
    int rc = 0;
    long long n = 0;
    std::int64_t last_ts = 0;
    while (count < 0 || n < count) {
        if (log) {
            vdc::dump::CanRecord r;
            const auto next = log->next(r);
            if (next == vdc::dump::CandumpReader::Next::end) break;
            if (next == vdc::dump::CandumpReader::Next::error) {
                spdlog::error("{} (after {} frames)", log->error(), n);
                rc = 2;
                break;
            }
            ++n;
            tracker.record();
            last_ts = r.timestamp_ns;
            times.record(r.timestamp_ns);
            if (dumper) {
                const std::vector<std::uint8_t> rec = vdc::dump::socketcan_record(r);
                pcap_pkthdr ph{};
                ph.ts.tv_sec = static_cast<time_t>(r.timestamp_ns / 1000000000);
                ph.ts.tv_usec = static_cast<suseconds_t>(r.timestamp_ns % 1000000000);  // ns: the dumper's precision
                ph.caplen = ph.len = static_cast<bpf_u_int32>(rec.size());
                pcap_dump(reinterpret_cast<u_char*>(dumper), &ph, rec.data());
            }
            take_can(r);
            continue;
        }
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
        tracker.record();
        if (dumper) pcap_dump(reinterpret_cast<u_char*>(dumper), hdr, data);
        const std::int64_t ts = static_cast<std::int64_t>(hdr->ts.tv_sec) * 1000000000 +
                                static_cast<std::int64_t>(hdr->ts.tv_usec) * (nano ? 1 : 1000);
        last_ts = ts;
        times.record(ts);
        if (link.source == Source::ethernet) {
            auto f = vdc::dump::decode_frame({data, hdr->caplen}, hdr->len, ts, cfg.ethertype, cfg.scales);
            emit(f);
        } else {
            vdc::dump::CanRecord cr;
            std::string why;
            if (vdc::dump::parse_can_record(link.can, {data, hdr->caplen}, ts, cr, why)) {
                take_can(cr);
            } else {
                // Not a CAN frame (another protocol on the "any" device, a cut record): other traffic.
                vdc::dump::DecodedFrame o;
                o.timestamp_ns = ts;
                o.link = vdc::dump::Link::can;
                o.captured = hdr->caplen;
                o.wire_length = hdr->len;
                o.can.event = vdc::dump::CanEvent::not_vdc;
                if (!summary && !json && !filter.active()) {
                    const std::string stamp = times.stamp(ts);
                    std::cout << stamp << (stamp.empty() ? "" : " ") << "not a CAN frame: " << why << '\n';
                }
                else if (summary) tracker.add(o);
            }
        }
        if (!iface.empty()) std::cout.flush();
    }
    g_handle = nullptr;
    if (link.source == Source::can) {
        events.clear();
        can_stream.finish(last_ts, events);
        for (auto& f : events) emit(f);
    }
    if (dumper) pcap_dump_close(dumper);
    pcap_close(h);
    if (summary) {
        auto s = tracker.finish();
        s.auth_key = tags.has_key();
        s.auth = tags.counts();
        std::cout.flush();
        if (json) {
            try {
                vdc::support::write_json(vdc::dump::summary_json(s), json_out);
            } catch (const std::exception& e) {
                return fail(e.what());
            }
        } else {
            std::cout << vdc::dump::summary_text(s);
        }
    }
    if (json_file.is_open()) {
        json_file.flush();
        if (!json_file) return fail("--json " + json_out + ": write failed");
    }
    std::cout.flush();
    return rc;
}
