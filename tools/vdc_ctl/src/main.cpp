// vdc-ctl: one management command to one module or all (enable, disable, stop, reset), a
// module's DIAGNOSTICS (diag), or a running master's live status (status, over its Unix socket).
// A module takes state commands only from the station that configured it (docs/protocol.md
// §5.4), and a cycling master's modules are its own: vdc-ctl says so before sending, and sends
// only STOP (the safe direction) while a master cycles unless --force.
// Exit 0: every addressed module accepted (or answered diag / the master answered status);
// 1: a module refused, did not answer or was not found, or the bus failed; 2: a usage error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include "status_client.hpp"
#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/station/module_text.hpp"
#include "vdcbus/station/open_station.hpp"
#include "vdcbus/station/station.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

using namespace vdc;

std::optional<proto::StateCommandCode> command_code(const std::string& c) {
    if (c == "enable") return proto::StateCommandCode::enable;
    if (c == "disable") return proto::StateCommandCode::disable;
    if (c == "stop") return proto::StateCommandCode::stop;
    if (c == "reset") return proto::StateCommandCode::reset;
    return std::nullopt;
}

// The state a module is in once it carried the command out.
proto::ModuleState state_after(proto::StateCommandCode c) {
    switch (c) {
        case proto::StateCommandCode::enable: return proto::ModuleState::enabled;
        case proto::StateCommandCode::stop: return proto::ModuleState::stopped;
        case proto::StateCommandCode::disable:
        case proto::StateCommandCode::reset: break;
    }
    return proto::ModuleState::configured;
}

bool matches(const station::FoundModule& m, const std::string& which) {
    if (which == "all") return true;
    if (station::text_of(m.discovery.name) == which || drv::to_string(m.station) == which) return true;
    return !which.empty() && which.find_first_not_of("0123456789") == std::string::npos && which.size() <= 3 &&
           std::stoi(which) == m.address && m.address != 0;
}

}  // namespace

int main(int argc, char** argv) {
    std::string command, bus_text, which, json_file, auth_key, log_file, socket_path = "/run/vdcbus/master.sock";
    double wait_ms = 200.0, timeout_ms = 100.0;
    bool force = false;
    CLI::App app{
        "vdc-ctl: one management command to modules on a vdcbus bus, or a running master's status.\n"
        "  vdc-ctl --bus eth:IF --module NAME|ADDRESS|STATION|all enable|disable|stop|reset\n"
        "  vdc-ctl --bus eth:IF --module ... diag      DIAGNOSTICS: state, faults, owner, counters (read-only)\n"
        "  vdc-ctl [--socket PATH] status              the live status of a running vdc-master\n"
        "A module takes state commands only from the station that configured it (run vdc-ctl on that\n"
        "station's interface, e.g. to RESET modules a stopped master left in fault) and vdc-ctl says why\n"
        "before it sends anything that would be refused. While a master is cycling on the bus only stop\n"
        "is sent (the safe direction) unless --force. With keyed tags (--auth-key) only reset can be sent\n"
        "(the takeover RESET); its answer is then confirmed by DIAGNOSTICS. Exit 0: every addressed\n"
        "module accepted (diag: answered; status: the master answered); 1: refused, no answer, none\n"
        "found, or the bus or socket failed; 2: a bad command line."};
    vdc::support::add_version_flag(app, "vdc-ctl");
    app.add_option("command", command, "enable | disable | stop | reset | diag | status")
        ->required()
        ->check(CLI::IsMember({"enable", "disable", "stop", "reset", "diag", "status"}));
    app.add_option("--bus", bus_text, "eth:IFACE or can:IFACE (every command but status)");
    app.add_option("--module", which, "The module: its name, address, station (MAC or CAN node) or 'all'");
    app.add_option("--socket", socket_path, "status: the master's --status-socket")->capture_default_str();
    app.add_option("--wait", wait_ms, "How long answers to DISCOVERY are collected, ms")
        ->check(CLI::Range(1.0, 10000.0))
        ->capture_default_str();
    app.add_option("--timeout", timeout_ms, "Per request and try (3 tries), ms")
        ->check(CLI::Range(1.0, 10000.0))
        ->capture_default_str();
    app.add_flag("--force", force, "Send even while a master is cycling on the bus");
    app.add_option("--auth-key", auth_key, "The bus key file (docs/security.md)");
    app.add_option("--json", json_file, "Write the outcome as JSON here ('-': stdout)");
    app.add_option("--log", log_file, "Also append the program's messages to this file");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    if (!vdc::support::open_program_log("vdc-ctl", log_file)) return 2;

    auto write_json = [&](const nlohmann::ordered_json& j) {
        if (json_file.empty()) return true;
        try {
            vdc::support::write_json(j, json_file);
            return true;
        } catch (const std::exception& e) {
            spdlog::error("--json: {}", e.what());
            return false;
        }
    };

    if (command == "status") {
        try {
            const nlohmann::ordered_json s = ctl::query_master_status(socket_path);
            if (!write_json(s)) return 2;
            if (json_file != "-") std::fputs(ctl::status_text(s).c_str(), stdout);
            return 0;
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            return 1;
        }
    }
    if (bus_text.empty() || which.empty()) {
        spdlog::error("{} needs --bus and --module (see --help)", command);
        return 2;
    }
    const std::optional<proto::StateCommandCode> code = command_code(command);
    if (code && !auth_key.empty() && *code != proto::StateCommandCode::reset) {
        spdlog::error("{} with --auth-key: {}", command,
                      *station::command_refusal(proto::DiagnosticsReply{}, {}, *code, true));
        return 2;
    }
    station::ToolBus tool;
    try {
        tool = station::open_tool_bus(bus_text, auth_key, timeout_ms);
    } catch (const station::ToolBusError& e) {
        spdlog::error("{}", e.what());
        return e.exit_code();
    }
    const auto* bus = &tool.spec;
    station::OpenedBus& opened = tool.bus;
    const station::StationOptions& so = tool.options;
    station::Station st(*opened.transport, so);

    auto found = st.discover(static_cast<std::int64_t>(wait_ms * 1e6));
    std::vector<station::FoundModule> chosen;
    for (auto& m : found)
        if (matches(m, which)) chosen.push_back(m);
    if (chosen.empty()) {
        spdlog::error("no module '{}' answered DISCOVERY on {} ({} module(s) did)", which, drv::to_string(*bus),
                      found.size());
        return 1;
    }
    const bool cycling = st.activity().a_requests > 0;
    if (code && cycling && *code != proto::StateCommandCode::stop && !force) {
        spdlog::error("a master is cycling on this bus ({}, session {}): its modules are its own; only stop is sent "
                      "while it runs (--force to send {} anyway)",
                      drv::to_string(st.activity().master), st.activity().session, command);
        return 1;
    }

    nlohmann::ordered_json out;
    out["command"] = command;
    out["bus"] = drv::to_string(*bus);
    out["modules"] = nlohmann::ordered_json::array();
    bool all_ok = true;
    for (auto& m : chosen) {
        const std::string name = station::text_of(m.discovery.name);
        nlohmann::ordered_json r;
        r["name"] = name;
        r["station"] = drv::to_string(m.station);
        std::string problem;
        const auto before = st.diagnostics(m, problem);
        if (!before) {
            spdlog::error("{}: {}", name, problem);
            r["ok"] = false;
            r["error"] = problem;
            out["modules"].push_back(r);
            all_ok = false;
            continue;
        }
        r["before"] = station::diagnostics_json(*before, opened.can);
        if (!code) {  // diag
            r["ok"] = true;
            std::printf("%s (%s, address %u): %s, faults %s, session %u (%s), owner %s, watchdog %u periods\n  ",
                        name.c_str(), drv::to_string(m.station).c_str(), m.address, proto::to_string(before->state),
                        proto::fault_text(before->fault_bits).c_str(), before->session,
                        (before->flags & proto::kDiagOwned) ? "on" : "ended",
                        station::owner_text(before->owner, opened.can).c_str(), before->watchdog_periods);
            for (std::size_t i = 0; i < proto::diag::count; ++i)
                std::printf("%s=%u%s", proto::diagnostic_counter_name(i), before->counters[i],
                            i + 1 < proto::diag::count ? " " : "\n");
            out["modules"].push_back(r);
            continue;
        }
        if (const auto no = station::command_refusal(*before, so.identity, *code, so.key.has_value())) {
            spdlog::error("{}: {} not sent: {}", name, command, *no);
            r["ok"] = false;
            r["error"] = *no;
            out["modules"].push_back(r);
            all_ok = false;
            continue;
        }
        problem.clear();
        const auto report = st.command(m, *code, before->session, problem);
        std::string after_problem;
        const auto after = st.diagnostics(m, after_problem);
        // The module's own answer; with a key its report is under a session key this station
        // lacks, so DIAGNOSTICS (bus key) confirms the state instead.
        bool ok = report ? report->result == proto::ReportResult::accepted
                         : after && after->state == state_after(*code) && so.key.has_value();
        const std::string verdict = report ? proto::to_string(report->result)
                                   : ok    ? "accepted (confirmed by DIAGNOSTICS)"
                                           : problem;
        if (after) r["after"] = station::diagnostics_json(*after, opened.can);
        r["ok"] = ok;
        r["result"] = verdict;
        out["modules"].push_back(r);
        if (!ok) all_ok = false;
        const auto line = fmt::format("{}: {} {}: {} -> {}{}", name, command, verdict, proto::to_string(before->state),
                                      after ? proto::to_string(after->state) : "?",
                                      after && after->fault_bits != 0 ? " (faults " + proto::fault_text(after->fault_bits) + ")" : "");
        if (ok)
            spdlog::info("{}", line);
        else
            spdlog::error("{}", line);
    }
    if (!write_json(out)) return 2;
    return all_ok ? 0 : 1;
}
