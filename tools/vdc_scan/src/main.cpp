// vdc-scan: who is on the bus. DISCOVERY to all, then each module's DIAGNOSTICS (state, faults,
// owner, counters) and, with -v, its descriptor: all read-only, so it runs beside a cycling
// master without touching its session (modules answer the asker alone). Exit 0 when at least
// one module answered (or --expect matched), 1 when none did, 2 on a usage or input error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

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

void print_table(const std::vector<station::FoundModule>& found, bool can, bool verbose) {
    std::printf("%-4s %-12s %-16s %-10s %-12s %-24s %-16s %-17s %s\n", "addr", "name", "serial", "firmware", "state",
                "faults", "profiles", "descriptor", "station");
    for (const auto& m : found) {
        const auto& d = m.diagnostics;
        std::printf("%-4u %-12s %-16s %-10s %-12s %-24s %-16s %-17s %s\n", m.address,
                    station::text_of(m.discovery.name).c_str(), station::text_of(m.discovery.serial).c_str(),
                    station::firmware_text(m.discovery).c_str(),
                    proto::to_string(d ? d->state : m.discovery.state),
                    d ? proto::fault_text(d->fault_bits).c_str() : "?",
                    station::profiles_text(m.discovery.profiles).c_str(),
                    station::hash_prefix(m.discovery.descriptor_hash).c_str(), drv::to_string(m.station).c_str());
        if (!verbose) continue;
        if (d) {
            std::printf("     session %u (%s), owner %s, watchdog %u periods, saturation %u\n     counters:", d->session,
                        (d->flags & proto::kDiagOwned) ? "on" : "ended", station::owner_text(d->owner, can).c_str(),
                        d->watchdog_periods, d->saturation_count);
            for (std::size_t i = 0; i < proto::diag::count; ++i)
                std::printf(" %s=%u", proto::diagnostic_counter_name(i), d->counters[i]);
            std::printf("\n");
        }
        if (m.descriptor) std::printf("     descriptor (%zu bytes):\n%s\n", m.descriptor->size(), m.descriptor->c_str());
    }
}

}  // namespace

int main(int argc, char** argv) {
    std::string bus_text, json_file, auth_key, log_file;
    double wait_ms = 200.0, timeout_ms = 100.0;
    bool verbose = false;
    int expect = -1;
    CLI::App app{
        "vdc-scan: list the modules on a vdcbus bus without enabling anything. Sends DISCOVERY to all and, to\n"
        "each module that answers, DIAGNOSTICS (state, fault bits by name, session, owner, counters); with -v\n"
        "also reads its descriptor. Every request is read-only and each module answers the asker alone, so a\n"
        "running master's session is not disturbed; a master seen cycling is reported. With keyed tags\n"
        "(--auth-key) requests are tagged and answers checked. Needs CAP_NET_RAW on Ethernet.\n"
        "Exit 0: modules found (and --expect matched); 1: none answered, --expect missed, or the bus failed;\n"
        "2: a bad command line or key file."};
    vdc::support::add_version_flag(app, "vdc-scan");
    app.add_option("--bus", bus_text, "eth:IFACE or can:IFACE")->required();
    app.add_option("--wait", wait_ms, "How long answers to DISCOVERY are collected, ms")
        ->check(CLI::Range(1.0, 10000.0))
        ->capture_default_str();
    app.add_option("--timeout", timeout_ms, "Per request and try (3 tries), ms")
        ->check(CLI::Range(1.0, 10000.0))
        ->capture_default_str();
    app.add_flag("-v,--verbose", verbose, "Counters and the descriptor of each module");
    app.add_option("--expect", expect, "Exit 1 unless exactly this many modules answer")->check(CLI::Range(0, 254));
    app.add_option("--auth-key", auth_key, "The bus key file (docs/security.md): tag requests, check answers");
    app.add_option("--json", json_file, "Write the modules as JSON here ('-': stdout, instead of the table)");
    app.add_option("--log", log_file, "Also append the program's messages to this file");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    if (!vdc::support::open_program_log("vdc-scan", log_file)) return 2;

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
    for (auto& m : found) {
        std::string problem;
        m.diagnostics = st.diagnostics(m, problem);
        if (!m.diagnostics) spdlog::warn("{} ({}): {}", station::text_of(m.discovery.name), drv::to_string(m.station), problem);
        if (verbose) {
            problem.clear();
            m.descriptor = st.descriptor(m, problem);
            if (!m.descriptor) spdlog::warn("{}: descriptor: {}", station::text_of(m.discovery.name), problem);
        }
    }
    const auto& act = st.activity();
    if (act.a_requests > 0)
        spdlog::info("a master is cycling on this bus: {} (session {}); nothing of its session was touched",
                     drv::to_string(act.master), act.session);
    if (act.refused_tags > 0) spdlog::warn("{} answer(s) had a tag that did not check with the key", act.refused_tags);
    if (found.empty())
        spdlog::error("no module answered DISCOVERY on {} within {} ms{}", drv::to_string(*bus), wait_ms,
                      so.key ? "" : " (a bus with keyed tags needs --auth-key)");

    if (!json_file.empty()) {
        nlohmann::ordered_json j;
        j["bus"] = drv::to_string(*bus);
        j["station"] = drv::to_string(opened.transport->local_address());
        j["master_cycling"] = act.a_requests > 0;
        j["master"] = act.a_requests > 0 ? nlohmann::ordered_json(drv::to_string(act.master)) : nlohmann::ordered_json();
        j["modules"] = nlohmann::ordered_json::array();
        for (const auto& m : found) j["modules"].push_back(station::module_json(m, opened.can));
        try {
            vdc::support::write_json(j, json_file);
        } catch (const std::exception& e) {
            spdlog::error("--json: {}", e.what());
            return 2;
        }
    }
    if (json_file != "-") print_table(found, opened.can, verbose);
    if (found.empty()) return 1;
    if (expect >= 0 && static_cast<int>(found.size()) != expect) {
        spdlog::error("{} module(s) answered, --expect {}", found.size(), expect);
        return 1;
    }
    return 0;
}
