// vdc_support: the JSON writer, the percentile, the finite-number reader, the program logger,
// and the profile names of protocol/config.hpp that every program parses and prints.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unistd.h>

#include "vdcbus/protocol/config.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/number_field.hpp"
#include "vdcbus/support/percentile.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

namespace fs = std::filesystem;
using namespace vdc::support;

fs::path temp_dir() {
    const fs::path d = fs::temp_directory_path() / ("vdc-support-test-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
}

std::string slurp(const fs::path& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

TEST(Percentile, NearestRank) {
    std::vector<double> v;
    for (int i = 1000; i >= 1; --i) v.push_back(i);  // unsorted on purpose
    EXPECT_DOUBLE_EQ(percentile(v, 50), 500);
    EXPECT_DOUBLE_EQ(percentile(v, 99), 990);
    EXPECT_DOUBLE_EQ(percentile(v, 99.9), 999);
    EXPECT_DOUBLE_EQ(percentile(v, 100), 1000);
    EXPECT_DOUBLE_EQ(percentile(v, 0), 1);
    EXPECT_DOUBLE_EQ(percentile(v, 150), 1000) << "p is clamped to [0, 100]";
    EXPECT_DOUBLE_EQ(percentile(std::vector<double>{}, 50), 0);
    const std::vector<double> three{30, 10, 20};
    EXPECT_DOUBLE_EQ(percentile(three, 50), 20);  // rank ceil(1.5) = 2
    EXPECT_DOUBLE_EQ(percentile(three, 34), 20);  // rank ceil(1.02) = 2
    EXPECT_DOUBLE_EQ(percentile(three, 33), 10);  // rank ceil(0.99) = 1
    const std::vector<double> sorted{1, 2, 3, 4};
    EXPECT_DOUBLE_EQ(percentile_of_sorted(sorted, 75), 3);
    EXPECT_DOUBLE_EQ(percentile_of_sorted(sorted, 76), 4);
}

TEST(NumberField, FiniteNumbersOnly) {
    EXPECT_EQ(to_finite_double("0.5"), 0.5);
    EXPECT_EQ(to_finite_double(" -2 \r"), -2.0);
    EXPECT_EQ(to_finite_double("+1.5e-3"), 1.5e-3);
    EXPECT_EQ(to_finite_double("1e308"), 1e308);
    for (const char* bad : {"nan", "NaN", "-nan", "inf", "-inf", "+inf", "infinity", "1e999", "-1e999", "1.5x",
                            "1 2", "0x10", "", "   ", "+", "+-1", "--1", "abc"})
        EXPECT_FALSE(to_finite_double(bad).has_value()) << "'" << bad << "'";
}

TEST(NumberField, ErrorNamesFileLineColumnAndForm) {
    auto message = [](std::string_view line) {
        try {
            parse_csv_numbers(line, "traj.csv", 7);
        } catch (const NumberFieldError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string form = " (expected " + std::string(kFiniteNumberForm) + ")";
    EXPECT_EQ(message("0,nan,1"), "traj.csv:7: column 2: 'nan' is not a finite number" + form);
    EXPECT_EQ(message("0,1,inf"), "traj.csv:7: column 3: 'inf' is not a finite number" + form);
    EXPECT_EQ(message("-inf,1"), "traj.csv:7: column 1: '-inf' is not a finite number" + form);
    EXPECT_EQ(message("0, 1e999"), "traj.csv:7: column 2: '1e999' is not a finite number" + form);
    EXPECT_EQ(message("0,1.0abc"), "traj.csv:7: column 2: '1.0abc' is not a finite number" + form);
    EXPECT_EQ(message("0,,1"), "traj.csv:7: column 2: '' is not a finite number" + form);
    EXPECT_EQ(message("0,1,"), "traj.csv:7: column 3: '' is not a finite number" + form) << "trailing comma";
}

TEST(NumberField, GoodFileReadsEveryValueExactly) {
    const fs::path p = temp_dir() / "good.csv";
    std::ofstream(p) << "t,q_1,q_2\n0,0.1,-0.2\n0.001, 0.10000000000000001 ,+3e-5\r\n";
    std::ifstream in(p);
    std::string line;
    std::getline(in, line);
    const auto header = split_csv_line(line);
    ASSERT_EQ(header.size(), 3u);
    for (auto h : header) EXPECT_FALSE(looks_numeric(h)) << h;
    std::vector<std::vector<double>> rows;
    for (std::size_t no = 2; std::getline(in, line); ++no) rows.push_back(parse_csv_numbers(line, p.string(), no));
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0], (std::vector<double>{0, 0.1, -0.2}));
    EXPECT_EQ(rows[1], (std::vector<double>{0.001, 0.1, 3e-5}));
    EXPECT_TRUE(looks_numeric("nan"));
    EXPECT_TRUE(looks_numeric("-inf"));
    EXPECT_TRUE(looks_numeric("2x"));
    fs::remove_all(p.parent_path());
}

TEST(JsonOutput, PrettyTwoSpacesInInsertionOrder) {
    nlohmann::ordered_json j = {{"zeta", 1}, {"alpha", {{"p50", 0.5}, {"name", "m\"1\n"}}}, {"none", nullptr}};
    EXPECT_EQ(json_text(j),
              "{\n  \"zeta\": 1,\n  \"alpha\": {\n    \"p50\": 0.5,\n    \"name\": \"m\\\"1\\n\"\n  },\n"
              "  \"none\": null\n}\n");
    const fs::path p = temp_dir() / "out.json";
    write_json(j, p.string());
    EXPECT_EQ(nlohmann::ordered_json::parse(slurp(p)), j);
    // Invalid UTF-8 (a raw byte from a device name) is replaced, not an exception.
    EXPECT_NO_THROW(json_text({{"name", std::string("\xff")}}));
    fs::remove_all(p.parent_path());
}

TEST(JsonOutput, WriteFailureNamesTheFile) {
    try {
        write_json({{"a", 1}}, "/nonexistent-dir/x.json");
        FAIL() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()), "--json /nonexistent-dir/x.json: cannot create: No such file or directory");
    }
    if (fs::exists("/dev/full")) {
        try {
            write_json({{"a", std::string(100000, 'x')}}, "/dev/full");
            FAIL() << "no error";
        } catch (const std::runtime_error& e) {
            EXPECT_EQ(std::string(e.what()), "--json /dev/full: cannot write: No space left on device");
        }
    }
}

TEST(ProgramLog, PlainPrefixForInfoLevelAboveIt) {
    const fs::path p = temp_dir() / "prog.log";
    const auto previous = spdlog::default_logger();
    auto logger = make_program_logger("vdc-test", p.string());
    EXPECT_EQ(spdlog::default_logger(), logger);
    spdlog::info("started {} modules", 6);
    spdlog::warn("late");
    spdlog::error("broken");
    logger->flush();
    const std::string text = slurp(p);
    EXPECT_NE(text.find("] vdc-test: started 6 modules\n"), std::string::npos) << text;
    EXPECT_NE(text.find("] vdc-test: warning: late\n"), std::string::npos) << text;
    EXPECT_NE(text.find("] vdc-test: error: broken\n"), std::string::npos) << text;
    spdlog::set_default_logger(previous);
    fs::remove_all(p.parent_path());
}

TEST(ProfileNames, RoundTripAndRejectOthers) {
    using vdc::proto::Profile;
    EXPECT_EQ(vdc::proto::to_string(Profile::compact16), "compact16");
    EXPECT_EQ(vdc::proto::to_string(Profile::full32), "full32");
    for (auto name : vdc::proto::kProfileNames) {
        const auto p = vdc::proto::parse_profile(name);
        ASSERT_TRUE(p.has_value()) << name;
        EXPECT_EQ(vdc::proto::to_string(*p), name);
    }
    for (const char* bad : {"", "Compact16", "full32 ", "compact", "full64"})
        EXPECT_FALSE(vdc::proto::parse_profile(bad).has_value()) << "'" << bad << "'";
}

}  // namespace
