// The command-line habits every program shares (README.md, "Command-line habits"), checked
// on the built programs themselves: `--version` prints "PROGRAM VERSION" and exits 0, `--help`
// exits 0 and lists --version and --json, an unknown option exits 2, and so does a value
// outside its range, naming the option and the range.
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "command_output.hpp"

namespace {

struct Program {
    std::string name, path;
};

std::vector<Program> programs() {
    std::vector<Program> out;
    const std::string all = VDC_PROGRAMS;
    std::size_t at = 0;
    while (at < all.size()) {
        std::size_t end = all.find(',', at);
        if (end == std::string::npos) end = all.size();
        const std::string item = all.substr(at, end - at);
        const std::size_t eq = item.find('=');
        out.push_back({item.substr(0, eq), item.substr(eq + 1)});
        at = end + 1;
    }
    return out;
}

class EveryProgram : public testing::TestWithParam<Program> {};

TEST_P(EveryProgram, VersionPrintsItsNameAndTheProjectsVersion) {
    const auto [status, out] = vdc::test::command_output(GetParam().path + " --version");
    EXPECT_EQ(status, 0) << out;
    EXPECT_EQ(out, GetParam().name + " " + VDCBUS_VERSION + "\n");
}

TEST_P(EveryProgram, HelpExits0AndListsVersionAndJson) {
    const auto [status, out] = vdc::test::command_output(GetParam().path + " --help");
    EXPECT_EQ(status, 0) << out;
    EXPECT_NE(out.find("--version"), std::string::npos) << out;
    EXPECT_NE(out.find("--json"), std::string::npos) << out;
}

// (CLI11 reports a missing required option before an unknown one, so the message names
// whichever it met first; it always points to --help.)
TEST_P(EveryProgram, AnUnknownOptionIsAUsageErrorExit2) {
    const auto [status, out] = vdc::test::command_output(GetParam().path + " --no-such-option 1");
    EXPECT_EQ(status, 2) << out;
    EXPECT_NE(out.find("--help"), std::string::npos) << out;
}

INSTANTIATE_TEST_SUITE_P(All, EveryProgram, testing::ValuesIn(programs()),
                         [](const testing::TestParamInfo<Program>& i) {
                             std::string n;
                             for (char c : i.param.name) n += (c == '-' ? '_' : c);
                             return n;
                         });

// A value out of its range: exit 2, the option and the range in the message, short numbers.
TEST(CommandLine, AValueOutOfItsRangeIsAUsageErrorWithTheRange) {
    for (const Program& p : programs()) {
        if (p.name != "vdc-impair") continue;
        const auto [status, out] = vdc::test::command_output(p.path + " --a x --b y --queue 0");
        EXPECT_EQ(status, 2) << out;
        EXPECT_NE(out.find("--queue"), std::string::npos) << out;
        EXPECT_NE(out.find("65536"), std::string::npos) << out;
        EXPECT_LT(out.size(), 400u) << out;
        return;
    }
    FAIL() << "vdc-impair is not among the programs";
}

TEST(CommandLine, EveryProgramIsChecked) { EXPECT_EQ(programs().size(), 16u); }

}  // namespace
