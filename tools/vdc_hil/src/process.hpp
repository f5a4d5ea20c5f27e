// Child processes of vdc-hil: fork/exec with the output in a log file, their own process group
// (so the terminal's Ctrl-C reaches only vdc-hil, which then stops them in order) and
// PR_SET_PDEATHSIG SIGKILL (so nothing outlives a vdc-hil that is itself SIGKILLed).
#pragma once
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace vdc::hil {

struct ExitStatus {
    bool exited = false;  // true: normal exit with `code`; false: killed by `signal`
    int code = 0;
    int signal = 0;
    bool ok() const noexcept { return exited && code == 0; }
    std::string text() const;  // "exit status 1", "killed by signal 9 (Killed)"
};

// Runs argv to completion (a short command such as `ip ...`); stdout and stderr are captured
// together in `output`. Throws std::runtime_error if it cannot be started.
struct CommandResult {
    ExitStatus status;
    std::string output;
};
CommandResult run_command(const std::vector<std::string>& argv);
// The same, throwing std::runtime_error("<command>: <output>") unless it exits 0.
std::string run_checked(const std::vector<std::string>& argv);

class Child {
public:
    Child(std::string name, std::vector<std::string> argv, std::string log_path);
    Child(const Child&) = delete;
    Child& operator=(const Child&) = delete;
    Child(Child&&) noexcept;
    ~Child();  // SIGKILLs and reaps a child still running

    // fork + exec; throws std::runtime_error if exec fails (the child reports it via a pipe).
    void start();
    // Non-blocking: the exit status once the child has ended (reaped once, then remembered).
    std::optional<ExitStatus> poll();
    // Sends sig (no-op once ended).
    void signal(int sig);
    // sigqueue(2): the signal with an integer value (si_value), e.g. which module to close.
    void queue_signal(int sig, int value);
    // SIGTERM, wait up to `grace`, then SIGKILL and reap. Returns the exit status.
    ExitStatus stop(std::chrono::milliseconds grace);

    const std::string& name() const noexcept { return name_; }
    pid_t pid() const noexcept { return pid_; }
    bool running() { return pid_ > 0 && !poll(); }
    const std::string& log_path() const noexcept { return log_; }
    const std::vector<std::string>& argv() const noexcept { return argv_; }
    // The last `lines` lines of the child's log (for error reports).
    std::string log_tail(std::size_t lines) const;

private:
    std::string name_;
    std::vector<std::string> argv_;
    std::string log_;
    pid_t pid_ = -1;
    std::optional<ExitStatus> status_;
};

std::string join_command(const std::vector<std::string>& argv);

}  // namespace vdc::hil
