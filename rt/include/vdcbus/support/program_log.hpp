// The logger of a program's non-real-time messages (start-up, warnings, errors, statistics
// lines), on stderr as "PROGRAM: message" for info and "PROGRAM: warning: message" /
// "PROGRAM: error: message" above it. Real-time threads never call it: they push records into
// an rt::SpscRing that a non-RT thread drains into this logger.
#pragma once
#include <memory>
#include <string>
#include <string_view>

#include <spdlog/spdlog.h>

namespace vdc::support {

// Make the logger named `program`, install it as spdlog's default (so spdlog::info(...) goes to
// it) and return it. `log_file` non-empty: the same messages are appended there too, with a
// time stamp; throws spdlog::spdlog_ex if it cannot be opened. Level: info.
std::shared_ptr<spdlog::logger> make_program_logger(std::string_view program, const std::string& log_file = {});

// The same for a program's `--log FILE` (every program's option of that name means this: its
// messages, also to FILE): false, said on stderr naming the option and the reason, when FILE
// cannot be opened (the program then exits 2).
bool open_program_log(std::string_view program, const std::string& log_file);

// SIGINT, SIGTERM and SIGHUP call `handler` (which should only set a flag the program's loop
// reads): how every tool here is asked to stop, write its report and exit.
void on_stop_signals(void (*handler)(int));

}  // namespace vdc::support
