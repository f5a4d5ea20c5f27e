#include "vdcbus/support/program_log.hpp"

#include <signal.h>

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>

namespace vdc::support {
namespace {

// %* : "" for info and below, "warning: " / "error: " / "critical: " above, so an info line
// keeps the plain "PROGRAM: message" the programs have always printed.
class LevelPrefix final : public spdlog::custom_flag_formatter {
public:
    void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
        std::string_view s;
        switch (msg.level) {
            case spdlog::level::warn: s = "warning: "; break;
            case spdlog::level::err: s = "error: "; break;
            case spdlog::level::critical: s = "critical: "; break;
            default: break;
        }
        dest.append(s.data(), s.data() + s.size());
    }
    std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<LevelPrefix>(); }
};

std::unique_ptr<spdlog::formatter> formatter(const char* pattern) {
    auto f = std::make_unique<spdlog::pattern_formatter>();
    f->add_flag<LevelPrefix>('*').set_pattern(pattern);
    return f;
}

}  // namespace

std::shared_ptr<spdlog::logger> make_program_logger(std::string_view program, const std::string& log_file) {
    // Unbuffered stderr, no colour: lines reach a pipe (tests, vdc-hil) in order and whole.
    auto err = std::make_shared<spdlog::sinks::stderr_sink_mt>();
    err->set_formatter(formatter("%n: %*%v"));
    auto logger = std::make_shared<spdlog::logger>(std::string(program), err);
    if (!log_file.empty()) {
        auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(log_file, /*truncate=*/true);
        file->set_formatter(formatter("[%Y-%m-%d %H:%M:%S.%e] %n: %*%v"));
        logger->sinks().push_back(file);
    }
    logger->set_level(spdlog::level::info);
    logger->flush_on(spdlog::level::info);
    spdlog::set_default_logger(logger);
    return logger;
}

bool open_program_log(std::string_view program, const std::string& log_file) {
    try {
        make_program_logger(program, log_file);
        return true;
    } catch (const spdlog::spdlog_ex& e) {
        make_program_logger(program);
        spdlog::error("--log {}: {}", log_file, e.what());
        return false;
    }
}

void on_stop_signals(void (*handler)(int)) {
    struct sigaction sa {};
    sa.sa_handler = handler;
    sigemptyset(&sa.sa_mask);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &sa, nullptr);
}

}  // namespace vdc::support
