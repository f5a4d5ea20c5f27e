// vdc-replay: put the frames of a capture (pcap/pcapng from vdc-dump -w or tcpdump) back on an
// Ethernet bus, so that a module daemon can be tested against a recorded master, as can-utils'
// canplayer replays a CAN log. Every record is decoded with vdc-dump's decoder; the selection
// (default: the master's messages), the pacing and the unicast destinations are pure parts
// (selection.hpp, pacing.hpp, unicast_map.hpp); frames go out through the project's raw
// Ethernet transport, so their source is this interface's MAC. A candump log (--candump) is
// replayed onto a CAN interface instead (can_replay.hpp).
// Exit 0 every selected frame sent, 1 some could not be sent, 2 bad input or usage.
#include <CLI/CLI.hpp>
#include <pcap/pcap.h>

#include <algorithm>
#include <array>
#include <csignal>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "can_replay.hpp"
#include "ethertype_option.hpp"
#include "frame.hpp"
#include "pacing.hpp"
#include "selection.hpp"
#include "type_names.hpp"
#include "unicast_map.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

using namespace vdc;
using nlohmann::ordered_json;

volatile std::sig_atomic_t g_stop = 0;
void on_stop(int) { g_stop = 1; }

int fail(const std::string& msg) {
    spdlog::error("{}", msg);
    return 2;
}

std::string serial_of(const proto::DiscoveryReply& d) {
    return std::string(d.serial.data(), proto::fixed_text_length(d.serial));
}

// Sleeps until `deadline` (CLOCK_MONOTONIC, TIMER_ABSTIME) in steps of at most 100 ms, so that
// a signal ends a long gap of the capture promptly.
void sleep_until(std::int64_t deadline) {
    constexpr std::int64_t kStep = 100'000'000;
    while (!g_stop) {
        const std::int64_t now = rt::now_ns();
        if (now >= deadline) return;
        rt::sleep_until_ns(deadline - now > kStep ? now + kStep : deadline);
    }
}

struct Counts {
    std::uint64_t records = 0, sent = 0, skipped = 0, errors = 0, tagged = 0, live_replies = 0;
    std::map<std::string, std::uint64_t> skipped_by_reason;
    std::map<std::string, std::uint64_t> sent_by_type;
    std::map<std::string, std::uint64_t> errors_by_reason;
    std::int64_t max_late_ns = 0;  // timed / rate: the latest a frame went out after its deadline
    std::int64_t learn_wait_ns = 0;  // learn: time spent waiting for live modules' DISCOVERY_REPLYs
};

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "vdc-replay: replay a capture (pcap or pcapng of Ethernet frames, as vdc-dump -w or tcpdump -w write; or a "
        "candump log of CAN frames) onto an interface, to test a module daemon (vdc-moduled) against a recorded "
        "master. By default only the "
        "master's messages are sent (A_REQUEST, B, D, DISCOVERY_REQUEST, DESCRIPTOR_READ_REQUEST, CONFIGURE, "
        "STATE_COMMAND): the modules' replies are what the daemon under test answers. Frames that are not vdcbus, "
        "do not decode (CRC) or were cut by the snap length are skipped. Each frame is sent as recorded (header, "
        "payload, tag, CRC, padding) with this interface's MAC as its source: a daemon takes commands only from "
        "the station whose CONFIGURE it accepted, so replay a session from its CONFIGURE on (a whole recorded "
        "run from its start works). Frames the recorded master sent to one module go to the live module that "
        "answers the replayed DISCOVERY_REQUEST with the same serial (--unicast-to). Pacing: back to back by "
        "default; --timed keeps the capture's spacing (absolute deadlines on CLOCK_MONOTONIC, --speed scales it); "
        "--rate sends a fixed number of frames per second. A daemon with --auth required refuses a replay: keyed "
        "tags carry fresh nonces and session keys per session, so recorded tags do not check in a new one (by "
        "design, docs/security.md). CAN: --candump LOG replays a candump log (candump -l / -L) onto the SocketCAN "
        "interface -i (IFACE or can:IFACE): a message's segments are chosen together by its type (reassembled per "
        "identifier), the default 'master' being the master's functions 0, 2, 3, 4 and 7, and each frame is sent as "
        "recorded (identifier, FD or classic, bit-rate switch, data); node ids are fixed, so nothing is learned "
        "(--source, --unicast-to, --learn-timeout and --ethertype do not apply). Exit status: 0 every selected "
        "frame sent, 1 some could not be sent, 2 bad input or usage. See docs/debugging.md."};
    support::add_version_flag(app, "vdc-replay");
    std::string rfile, cfile, iface, json_out, log_file, type_list = "master", unicast = "learn", ethertype_text;
    std::vector<std::string> source_texts;
    bool timed = false;
    double speed = 1.0, rate = 0.0, learn_timeout_s = 2.0;
    long long count = -1;
    int priority = 0;
    auto* r_opt = app.add_option("-r,--read", rfile, "the capture file (pcap or pcapng, link type Ethernet)");
    auto* c_opt = app.add_option("--candump", cfile,
                                 "replay this candump log (can-utils 'candump -l' file or 'candump -L' output) onto "
                                 "the CAN interface -i");
    r_opt->excludes(c_opt);
    c_opt->excludes(r_opt);
    app.add_option("-i,--interface", iface,
                   "send on this interface (needs CAP_NET_RAW/root): Ethernet with -r, SocketCAN (IFACE or "
                   "can:IFACE) with --candump")
        ->required();
    auto* timed_opt = app.add_flag("--timed", timed,
                                   "keep the capture's timing: each frame is due at the start + its time stamp "
                                   "minus the first sent frame's (divided by --speed)");
    auto* speed_opt = app.add_option("--speed", speed, "with --timed: play this many times faster (0.5: half speed)")
                          ->check(CLI::PositiveNumber)
                          ->capture_default_str();
    speed_opt->needs(timed_opt);
    auto* rate_opt = app.add_option("--rate", rate,
                                    "send this many frames per second, evenly spaced, whatever the capture's timing")
                         ->check(CLI::Range(1e-3, 1e7));
    rate_opt->excludes(timed_opt);
    timed_opt->excludes(rate_opt);
    app.add_option("--type", type_list,
                   "send only these message types, a comma-separated list of " + dump::type_option_names() +
                       " (master: every type sent to modules, the master's and the operator tools' DIAGNOSTICS_REQUEST;"
                       " module: every type a module sends)")
        ->capture_default_str();
    auto* source_opt = app.add_option("--source", source_texts,
                   "send only frames whose recorded source MAC is this one (repeatable; default: any)");
    auto* unicast_opt = app.add_option("--unicast-to", unicast,
                   "where a frame the capture sent to one module's MAC goes: learn (the live module that answers "
                   "DISCOVERY with the serial the recorded one gave; the capture must hold its DISCOVERY_REPLY), "
                   "recorded (the capture's destination, e.g. the same daemon on the same interface), or a MAC "
                   "(every such frame there). Group and broadcast destinations are kept")
        ->capture_default_str();
    auto* learn_opt = app.add_option("--learn-timeout", learn_timeout_s,
                   "learn: seconds to wait for the live module's DISCOVERY_REPLY before a frame for it counts as an "
                   "error")
        ->check(CLI::Range(0.0, 60.0))
        ->capture_default_str();
    app.add_option("-c,--count", count, "stop after sending this many frames")->check(CLI::PositiveNumber);
    app.add_option("--priority", priority,
                   "SCHED_FIFO priority while replaying (1..99; 0 = SCHED_OTHER): on a busy host a time-shared "
                   "replay can fall milliseconds behind the capture's timing, and a daemon drops a D that comes "
                   "more than a period after its A request")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    auto* ethertype_opt = app.add_option("--ethertype", ethertype_text,
                                         "EtherType of the bus (default 0x88B5); other frames are skipped");
    for (auto* eth_only : {source_opt, unicast_opt, learn_opt, ethertype_opt}) eth_only->excludes(c_opt);
    auto* json_opt = app.add_option("--json", json_out,
                                    "at the end, write the counts (records, sent, skipped by reason, errors) as JSON "
                                    "to FILE or '-' (stdout, also when no FILE is given)")
                         ->expected(0, 1)
                         ->default_str("-");
    app.add_option("--log", log_file, "also write the messages to this file (with time stamps)");
    if (const auto rc = support::parse_command_line(app, argc, argv)) return *rc;
    if (!support::open_program_log("vdc-replay", log_file)) return 2;
    if (rfile.empty() && cfile.empty()) return fail("give -r/--read CAPTURE (Ethernet) or --candump LOG (CAN)");

    replay::Selection sel;
    try {
        sel.types = dump::parse_type_list(type_list);
    } catch (const std::exception& e) {
        return fail(std::string("--type: ") + e.what());
    }
    try {
        for (const auto& s : source_texts) sel.sources.push_back(replay::parse_mac(s));
    } catch (const std::exception& e) {
        return fail(std::string("--source: ") + e.what());
    }
    replay::UnicastMap map;
    if (unicast == "learn") {
        map = replay::UnicastMap(replay::UnicastMap::Mode::learn);
    } else if (unicast == "recorded") {
        map = replay::UnicastMap(replay::UnicastMap::Mode::recorded);
    } else {
        try {
            map = replay::UnicastMap(replay::UnicastMap::Mode::fixed, replay::parse_mac(unicast));
        } catch (const std::exception& e) {
            return fail("--unicast-to: expected learn, recorded or a MAC: " + std::string(e.what()));
        }
    }
    proto::ProtocolConfig cfg;
    if (!ethertype_text.empty() && !vdc::dump::parse_ethertype(ethertype_text, cfg.ethertype))
        return fail("--ethertype '" + ethertype_text + "': expected a number in 0x0600..0xFFFF");
    replay::Pacing pacing;
    if (timed) pacing = {replay::Pacing::Mode::timed, speed, 0.0};
    if (rate_opt->count()) pacing = {replay::Pacing::Mode::rate, 1.0, rate};
    if (!cfile.empty()) {
        replay::CanReplayOptions co;
        co.log = cfile;
        co.interface = iface.starts_with("can:") ? iface.substr(4) : iface;
        if (co.interface.empty()) return fail("-i '" + iface + "': expected a CAN interface, as can0 or can:can0");
        co.types = sel.types;
        co.pacing = pacing;
        co.count = count;
        co.priority = priority;
        co.json = json_opt->count() > 0;
        co.json_out = json_out;
        support::on_stop_signals(on_stop);
        return replay::replay_candump(co, g_stop);
    }
    if (iface.starts_with("can:"))
        return fail("-i '" + iface + "': a pcap capture is replayed onto Ethernet; a CAN log with --candump LOG");

    char errbuf[PCAP_ERRBUF_SIZE] = {};
    pcap_t* h = pcap_open_offline_with_tstamp_precision(rfile.c_str(), PCAP_TSTAMP_PRECISION_NANO, errbuf);
    if (!h) return fail(rfile + ": " + errbuf);
    if (pcap_datalink(h) != DLT_EN10MB) {
        const int dlt = pcap_datalink(h);
        const char* name = pcap_datalink_val_to_name(dlt);
        pcap_close(h);
        return fail(rfile + ": link type " + std::to_string(dlt) + " (" + (name ? name : "?") +
                    ") is not Ethernet (DLT_EN10MB): vdc-replay replays Ethernet captures, and CAN traffic from a "
                                        "candump log (--candump)");
    }
    std::optional<drv::EthTransport> eth;
    try {
        drv::EthConfig ec;
        ec.interface = iface;
        ec.ethertype = cfg.ethertype;
        eth.emplace(ec);
    } catch (const std::exception& e) {
        pcap_close(h);
        return fail(iface + ": " + e.what());
    }
    support::on_stop_signals(on_stop);
    if (priority > 0) {
        rt::RealtimeSettings rs;
        rs.priority = priority;
        const rt::RealtimeReport rr = rt::apply_realtime(rs);
        if (!rr.warnings.empty()) spdlog::warn("{}", rr.warnings);
    }

    Counts n;
    std::array<std::uint8_t, 2048> rx{};
    // Frames that reached us: the live modules' DISCOVERY_REPLYs teach the unicast map.
    auto take_live = [&](const drv::Received& r) {
        const auto d = proto::decode_discovery_reply(std::span<const std::uint8_t>(rx.data(), r.length));
        if (!d.ok()) return;
        ++n.live_replies;
        map.live_reply(r.source.mac, serial_of(d.value.body));
    };
    auto drain = [&] {
        drv::Received r;
        while (eth->try_receive(rx, r) == drv::Status::ok) take_live(r);
    };
    auto error = [&](const std::string& reason, const std::string& msg) {
        if (n.errors_by_reason[reason]++ == 0) spdlog::warn("{} (further ones counted, not logged)", msg);
        ++n.errors;
    };
    std::set<proto::MacAddress> unmapped_logged;
    bool warned_tags = false;
    std::optional<std::int64_t> start_ns, first_capture_ns;
    const std::int64_t begin_ns = rt::now_ns();
    const bool nano = pcap_get_tstamp_precision(h) == PCAP_TSTAMP_PRECISION_NANO;
    int rc = 0;
    while (!g_stop && (count < 0 || static_cast<long long>(n.sent) < count)) {
        pcap_pkthdr* hdr = nullptr;
        const u_char* data = nullptr;
        const int r = pcap_next_ex(h, &hdr, &data);
        if (r == PCAP_ERROR_BREAK) break;
        if (r < 0) {
            spdlog::error("{}: after {} records: {}", rfile, n.records, pcap_geterr(h));
            rc = 2;
            break;
        }
        ++n.records;
        const std::int64_t ts = static_cast<std::int64_t>(hdr->ts.tv_sec) * 1000000000 +
                                static_cast<std::int64_t>(hdr->ts.tv_usec) * (nano ? 1 : 1000);
        const auto f = dump::decode_frame({data, hdr->caplen}, hdr->len, ts, cfg.ethertype, cfg.scales);
        // The recorded modules' serials, for --unicast-to learn, whether or not replies are sent.
        if (f.crc_ok && f.discovery_reply) map.recorded_reply(f.eth.src, serial_of(*f.discovery_reply));
        const replay::Verdict v = sel.judge(f);
        if (v != replay::Verdict::send) {
            ++n.skipped;
            ++n.skipped_by_reason[replay::verdict_name(v)];
            continue;
        }
        if (f.tag.tagged || (f.header.flags & proto::kFlagAuthTag)) {
            ++n.tagged;
            if (!warned_tags) {
                spdlog::warn("{}: the capture's frames carry keyed tags; they are sent as recorded, and a daemon "
                             "with --auth required refuses them (its session keys and nonces are new)", rfile);
                warned_tags = true;
            }
        }
        if (!start_ns) {
            start_ns = rt::now_ns();
            first_capture_ns = ts;
        }
        std::int64_t due = replay::due_ns(pacing, *start_ns, *first_capture_ns, ts, n.sent);
        sleep_until(due);
        if (g_stop) break;
        drain();
        const std::optional<proto::MacAddress> dst0 = map.destination(f.eth.dst);
        std::optional<proto::MacAddress> dst = dst0;
        if (!dst && !map.recorded_serial(f.eth.dst).empty()) {
            // The live module may still be answering the replayed DISCOVERY_REQUEST.
            const std::int64_t wait_start = rt::now_ns();
            const std::int64_t until = wait_start + static_cast<std::int64_t>(learn_timeout_s * 1e9);
            drv::Received rr;
            while (!dst && !g_stop && rt::now_ns() < until) {
                const auto st = eth->receive(rx, std::min(until, rt::now_ns() + 100'000'000), rr);
                if (st == drv::Status::ok) take_live(rr);
                dst = map.destination(f.eth.dst);
            }
            // The replay's clock stands still while it waits: the frames after keep their
            // spacing instead of going out in a burst to catch up.
            const std::int64_t waited = rt::now_ns() - wait_start;
            n.learn_wait_ns += waited;
            *start_ns += waited;
            due += waited;
        }
        const char* tname = dump::type_name(f.header.type);
        if (!dst) {
            const std::string serial = map.recorded_serial(f.eth.dst);
            if (unmapped_logged.insert(f.eth.dst).second)
                spdlog::warn("{} to {}: {}", tname, replay::mac_text(f.eth.dst),
                             serial.empty() ? "the capture holds no DISCOVERY_REPLY from this module, so it is not "
                                              "known which live module stands for it (--unicast-to recorded|MAC)"
                                            : "no live module answered DISCOVERY with serial '" + serial + "'");
            ++n.errors;
            ++n.errors_by_reason["no_destination"];
            continue;
        }
        if (pacing.mode != replay::Pacing::Mode::fast) n.max_late_ns = std::max(n.max_late_ns, rt::now_ns() - due);
        const std::span<const std::uint8_t> payload(data + proto::kEthHeaderBytes, hdr->caplen - proto::kEthHeaderBytes);
        drv::Status st = eth->send({*dst, 0}, payload);
        for (int retry = 0; st == drv::Status::tx_queue_full && retry < 100; ++retry) {
            std::this_thread::sleep_for(std::chrono::microseconds(50));
            st = eth->send({*dst, 0}, payload);
        }
        if (st != drv::Status::ok) {
            error(drv::to_string(st), std::string(tname) + ": send on " + iface + " failed: " + drv::to_string(st));
            continue;
        }
        ++n.sent;
        ++n.sent_by_type[tname];
    }
    pcap_close(h);
    drain();
    const double elapsed_s = static_cast<double>(rt::now_ns() - begin_ns) * 1e-9;
    spdlog::info("{}: {} records, {} sent, {} skipped, {} errors in {:.3f} s", rfile, n.records, n.sent, n.skipped,
                 n.errors, elapsed_s);
    if (json_opt->count()) {
        ordered_json j;
        j["file"] = rfile;
        j["interface"] = iface;
        j["source_mac"] = replay::mac_text(eth->mac());
        j["pacing"] = pacing.mode == replay::Pacing::Mode::fast    ? "fast"
                      : pacing.mode == replay::Pacing::Mode::timed ? "timed"
                                                                   : "rate";
        j["records"] = n.records;
        j["sent"] = n.sent;
        j["skipped"] = n.skipped;
        j["errors"] = n.errors;
        j["sent_by_type"] = n.sent_by_type;
        j["skipped_by_reason"] = n.skipped_by_reason;
        j["errors_by_reason"] = n.errors_by_reason;
        j["tagged"] = n.tagged;
        j["live_discovery_replies"] = n.live_replies;
        ordered_json learned = ordered_json::object();
        for (const auto& [rec, live] : map.learned()) learned[replay::mac_text(rec)] = replay::mac_text(live);
        j["unicast_map"] = learned;
        j["max_late_us"] = static_cast<double>(n.max_late_ns) * 1e-3;
        j["learn_wait_ms"] = static_cast<double>(n.learn_wait_ns) * 1e-6;
        j["elapsed_s"] = elapsed_s;
        j["interrupted"] = g_stop != 0;
        try {
            support::write_json(j, json_out);
        } catch (const std::exception& e) {
            return fail(e.what());
        }
    }
    if (rc) return rc;
    return n.errors ? 1 : 0;
}
