// Runs the vdc-budget binary with --json - (stdout), parses the output with a small strict JSON parser
// and compares it with compute_budget.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "vdcbus/protocol/budget.hpp"

namespace {

std::string run(const std::string& args, int& status) {
    std::string out;
    FILE* p = popen((std::string(VDC_BUDGET_BIN) + " " + args + " 2>&1").c_str(), "r");
    if (!p) return out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    status = pclose(p);
    return out;
}

// Strict enough JSON: objects, strings without escapes, numbers; flattens to "a.b" → text.
struct Json {
    explicit Json(const std::string& text) : s(text) {}
    const std::string& s;
    std::size_t i = 0;
    std::map<std::string, std::string> flat;
    void ws() { while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i; }
    bool expect(char c) { ws(); if (i < s.size() && s[i] == c) { ++i; return true; } return false; }
    bool string(std::string& out) {
        if (!expect('"')) return false;
        const std::size_t e = s.find('"', i);
        if (e == std::string::npos) return false;
        out = s.substr(i, e - i);
        i = e + 1;
        return true;
    }
    bool value(const std::string& key) {
        ws();
        if (i >= s.size()) return false;
        if (s[i] == '{') return object(key + ".");
        if (s[i] == '"') { std::string v; if (!string(v)) return false; flat[key] = v; return true; }
        const std::size_t st = i;
        while (i < s.size() && (std::isdigit(static_cast<unsigned char>(s[i])) || s[i] == '-' || s[i] == '.' || s[i] == 'e' || s[i] == '+')) ++i;
        if (st == i) return false;
        flat[key] = s.substr(st, i - st);
        return true;
    }
    bool object(const std::string& prefix) {
        if (!expect('{')) return false;
        if (expect('}')) return true;
        do {
            std::string k;
            if (!string(k) || !expect(':') || !value(prefix + k)) return false;
        } while (expect(','));
        return expect('}');
    }
    bool parse() { if (!object("")) return false; ws(); return i == s.size(); }
};

}  // namespace

TEST(VdcBudgetCli, JsonParsesAndMatchesLibrary) {
    int st = -1;
    const std::string out = run("--bus eth100 --modules 12 --rate 1000 --profile compact16 --json -", st);
    ASSERT_EQ(st, 0) << out;
    Json j{out};
    ASSERT_TRUE(j.parse()) << "not JSON at byte " << j.i << ":\n" << out;
    for (const char* k : {"package_bytes.A", "package_bytes.B", "package_bytes.C", "package_bytes.D", "frame_bytes_per_cycle",
                          "wire_us_per_cycle", "period_share", "max_modules_at_rate", "max_rate_hz"})
        EXPECT_EQ(j.flat.count(k), 1u) << k;
    const auto b = vdc::proto::compute_budget(vdc::proto::parse_bus("eth100").value, vdc::proto::Profile::compact16, 12, 1000);
    ASSERT_TRUE(b.ok());
    EXPECT_EQ(std::stoul(j.flat["package_bytes.B"]), 34u);
    EXPECT_EQ(std::stoul(j.flat["frame_bytes_per_cycle"]), b.value.frame_bytes_per_cycle);
    EXPECT_NEAR(std::stod(j.flat["wire_us_per_cycle"]), 214.08, 1e-6);  // printed with 6 decimals
    EXPECT_EQ(std::stoul(j.flat["max_modules_at_rate"]), 59u);
}

TEST(VdcBudgetCli, CanFdJsonAndPaper) {
    int st = -1;
    const std::string out = run("--bus canfd:1M/5M --modules 1 --json -", st);
    ASSERT_EQ(st, 0) << out;
    Json j{out};
    ASSERT_TRUE(j.parse()) << out;
    EXPECT_NEAR(std::stod(j.flat["wire_us_per_cycle"]), 608.0, 1e-6);
    const std::string paper = run("--paper", st);
    ASSERT_EQ(st, 0) << paper;
    EXPECT_NE(paper.find("76.8 Mbit/s"), std::string::npos) << paper;
    EXPECT_NE(paper.find("214.08 us"), std::string::npos) << paper;
}

TEST(VdcBudgetCli, BadBusIsExplained) {
    int st = 0;
    const std::string out = run("--bus ethx", st);
    EXPECT_NE(st, 0);
    EXPECT_NE(out.find("--bus 'ethx'"), std::string::npos) << out;
    EXPECT_NE(out.find("ethMBIT"), std::string::npos) << out;
}
