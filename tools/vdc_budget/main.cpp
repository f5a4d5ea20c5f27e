// vdc-budget: what a bus can carry. Frame sizes come from the protocol's encoders; the
// arithmetic is vdc::proto::compute_budget (protocol/include/vdcbus/protocol/budget.hpp).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "vdcbus/protocol/budget.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

using namespace vdc::proto;

namespace {

nlohmann::ordered_json budget_object(const Budget& b) {
    auto ex = [](const ExchangeLoad& x) {
        return nlohmann::ordered_json{{"frames", x.frames}, {"frame_bytes", x.frame_bytes}, {"wire_us", x.wire_us}};
    };
    nlohmann::ordered_json j = {
        {"bus", to_string(b.bus)},
        {"bitrate_bps", b.bus.bitrate},
        {"data_bitrate_bps", b.bus.data_bitrate},
        {"profile", to_string(b.profile)},
        {"modules", b.modules},
        {"rate_hz", b.rate_hz},
        {"share_limit", b.share_limit},
        {"tag_bytes", b.tag_bytes},
        {"package_bytes",
         {{"A", b.package_bytes[0]}, {"B", b.package_bytes[1]}, {"C", b.package_bytes[2]}, {"D", b.package_bytes[3]}}},
        {"exchanges",
         {{"a_request", ex(b.a_request)}, {"a_reply", ex(b.a_reply)}, {"b", ex(b.b)}, {"c_reply", ex(b.c_reply)},
          {"d", ex(b.d)}}},
        {"frames_per_cycle", b.frames_per_cycle},
        {"frame_bytes_per_cycle", b.frame_bytes_per_cycle},
    };
    if (b.bus.kind == BusKind::eth) j["wire_bytes_per_cycle"] = b.wire_bytes_per_cycle;
    j["wire_us_per_cycle"] = b.wire_us_per_cycle;
    j["period_us"] = b.period_us;
    j["period_share"] = b.period_share;
    j["max_modules_at_rate"] = b.max_modules_at_rate;
    j["max_rate_hz"] = b.max_rate_hz;
    return j;
}

// --json FILE|-: false (and said) when it cannot be written.
bool write_report(const nlohmann::ordered_json& j, const std::string& file) {
    try {
        vdc::support::write_json(j, file);
        return true;
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return false;
    }
}

void print_text(const Budget& b) {
    std::printf("bus %s, profile %s, %zu modules at %.1f Hz (period %.1f us, bus share limit %.2f, tag %zu bytes)\n",
                to_string(b.bus).c_str(), std::string(to_string(b.profile)).c_str(), b.modules, b.rate_hz, b.period_us,
                b.share_limit, b.tag_bytes);
    std::printf("package bytes per module: A %zu, B %zu, C %zu, D %zu (B triggers C: no C request)\n",
                b.package_bytes[0], b.package_bytes[1], b.package_bytes[2], b.package_bytes[3]);
    std::printf("%-10s %7s %12s %12s\n", "exchange", "frames", "frame bytes", "wire us");
    auto row = [](const char* n, const ExchangeLoad& x) {
        std::printf("%-10s %7zu %12zu %12.3f\n", n, x.frames, x.frame_bytes, x.wire_us);
    };
    row("A request", b.a_request);
    row("A reply", b.a_reply);
    row("B", b.b);
    row("C reply", b.c_reply);
    row("D", b.d);
    std::printf("cycle: %zu frames, %zu frame bytes", b.frames_per_cycle, b.frame_bytes_per_cycle);
    if (b.bus.kind == BusKind::eth) std::printf(" (%zu byte times with preamble, FCS, gap)", b.wire_bytes_per_cycle);
    std::printf(", %.3f us on the wire = %.2f %% of the period\n", b.wire_us_per_cycle, 100.0 * b.period_share);
    std::printf("largest module count at %.1f Hz: %zu; highest rate for %zu modules: %.1f Hz\n", b.rate_hz,
                b.max_modules_at_rate, b.modules, b.max_rate_hz);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "vdc-budget: bytes per exchange and cycle and wire time of one VDC cycle (A request, A replies, B, "
        "C replies, D) on a bus, with real framing overhead (Ethernet preamble, header, minimum payload, FCS, "
        "inter-frame gap; CAN worst-case bit stuffing). Frame sizes come from the protocol encoders "
        "(docs/protocol.md)."};
    std::string bus_text = "eth100";
    std::size_t modules = 12;
    double rate = 1000.0;
    double share = 1.0;
    std::string profile_text(to_string(Profile::compact16));
    std::string json_file;
    bool paper = false;
    app.add_option("--bus", bus_text,
                   "ethMBIT (eth100, eth1000, ...) | canfd:ARB/DATA | can:BITRATE; CAN rates in bit/s with optional k/M suffix, "
                   "e.g. canfd:1M/5M (ARB <= 1M, ARB <= DATA <= 12M), can:500k (<= 1M)")
        ->capture_default_str();
    app.add_option("--modules", modules, "number of modules n (1-254 on Ethernet, 1-126 on CAN)")
        ->check(CLI::Range(1, 254))
        ->capture_default_str();
    app.add_option("--rate", rate, "control rate in Hz (> 0)")->check(CLI::PositiveNumber)->capture_default_str();
    app.add_option("--profile", profile_text, "wire profile: compact16 (the seed's fixed point) or full32 (float32)")
        ->check(CLI::IsMember(std::vector<std::string>(kProfileNames.begin(), kProfileNames.end())))
        ->capture_default_str();
    app.add_option("--share", share, "fraction of the period the bus may use for the four exchanges (0 < share <= 1)")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    std::size_t tag_bytes = 0;
    app.add_option("--auth-tag", tag_bytes,
                   "bytes of authentication tag every message carries (16: the keyed tag of docs/protocol.md 3.6; 0 none)")
        ->check(CLI::Range(0, 255))
        ->capture_default_str();
    app.add_option("--json", json_file, "write the budget as one JSON object to FILE ('-': stdout, instead of the text)");
    app.add_flag("--paper", paper,
                 "print the seed's bit-rate arithmetic (8 bits x 40 bytes x 4 packages x n / 200 us) next to the "
                 "same cycle computed with full framing on --bus");
    vdc::support::add_version_flag(app, "vdc-budget");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    vdc::support::make_program_logger("vdc-budget");

    const Decoded<Bus> bus = parse_bus(bus_text);
    if (!bus.ok()) {
        spdlog::error("--bus '{}' is not a bus: use ethMBIT (e.g. eth100, eth1000; 1-400000), canfd:ARB/DATA (ARB <= 1M, ARB <= DATA <= 12M) "
                      "or can:BITRATE (<= 1M)",
                      bus_text);
        return 2;
    }
    if (bus.value.kind != BusKind::eth && modules > 126) {
        spdlog::error("--modules {} is out of range for CAN: 1-126 (7-bit node ids)", modules);
        return 2;
    }
    if (!(share > 0.0)) {
        spdlog::error("--share must be in (0, 1]");
        return 2;
    }
    const Profile profile = *parse_profile(profile_text);  // CLI::IsMember checked it
    const Decoded<Budget> b = compute_budget(bus.value, profile, modules, rate, share, tag_bytes);
    if (!b.ok()) {
        spdlog::error("cannot compute the budget: {}", to_string(b.error));
        return 1;
    }

    if (paper) {
        const double window = 200e-6;  // seed IV-B: communication limited to 200 us
        const double seed_bps = paper_bitrate(modules, window);
        const double framed_bits = b.value.wire_us_per_cycle * 1e-6 * b.value.bus.bitrate;
        if (!json_file.empty()) {
            if (!write_report({{"modules", modules},
                                      {"window_us", 200},
                                      {"paper_bitrate_bps", seed_bps},
                                      {"bus", to_string(b.value.bus)},
                                      {"framed_bits_per_cycle", framed_bits},
                                      {"framed_bitrate_bps", framed_bits / window},
                                      {"framed_wire_us", b.value.wire_us_per_cycle}},
                              json_file))
                return 1;
            if (json_file == "-") return 0;
        }
        std::printf("seed (Section IV-B): 8 bits x 40 bytes x 4 packages x %zu nodes / 200 us = %.1f Mbit/s\n", modules,
                    seed_bps / 1e6);
        std::printf("with framing, %s, %s: %zu frames, %.0f bits per cycle -> %.1f Mbit/s to fit 200 us; "
                    "at %.0f Mbit/s the cycle takes %.2f us\n",
                    to_string(b.value.bus).c_str(), std::string(to_string(profile)).c_str(), b.value.frames_per_cycle, framed_bits,
                    framed_bits / window / 1e6, b.value.bus.bitrate / 1e6, b.value.wire_us_per_cycle);
        if (b.value.bus.kind == BusKind::canfd)
            std::printf("(CAN FD: bits counted at the arbitration rate; the wire time mixes both rates)\n");
        return 0;
    }
    if (!json_file.empty() && !write_report(budget_object(b.value), json_file)) return 1;
    if (json_file != "-") print_text(b.value);
    return 0;
}
