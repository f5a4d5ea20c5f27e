#include "process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace vdc::hil {
namespace {

ExitStatus decode(int st) {
    ExitStatus e;
    if (WIFEXITED(st)) {
        e.exited = true;
        e.code = WEXITSTATUS(st);
    } else if (WIFSIGNALED(st)) {
        e.signal = WTERMSIG(st);
    }
    return e;
}

std::vector<char*> c_argv(const std::vector<std::string>& argv) {
    std::vector<char*> v;
    for (const auto& a : argv) v.push_back(const_cast<char*>(a.c_str()));
    v.push_back(nullptr);
    return v;
}

// In the child after fork: only async-signal-safe calls until exec.
[[noreturn]] void exec_child(const std::vector<char*>& argv, int out_fd, int err_pipe, bool own_group) {
    if (own_group) ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);
    int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, 0);
    ::dup2(out_fd, 1);
    ::dup2(out_fd, 2);
    ::execvp(argv[0], argv.data());
    const int e = errno;
    [[maybe_unused]] auto w = ::write(err_pipe, &e, sizeof e);
    ::_exit(127);
}

// fork/exec with a close-on-exec pipe that carries exec's errno back (empty = exec succeeded).
pid_t spawn(const std::vector<std::string>& argv, int out_fd, bool own_group) {
    int p[2];
    if (::pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
    auto av = c_argv(argv);
    const pid_t pid = ::fork();
    if (pid < 0) {
        ::close(p[0]);
        ::close(p[1]);
        throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
    }
    if (pid == 0) exec_child(av, out_fd, p[1], own_group);
    ::close(p[1]);
    int e = 0;
    ssize_t r;
    do r = ::read(p[0], &e, sizeof e);
    while (r < 0 && errno == EINTR);
    ::close(p[0]);
    if (r == static_cast<ssize_t>(sizeof e)) {
        int st;
        ::waitpid(pid, &st, 0);
        throw std::runtime_error("cannot run " + argv[0] + ": " + std::strerror(e));
    }
    return pid;
}

}  // namespace

std::string ExitStatus::text() const {
    if (exited) return "exit status " + std::to_string(code);
    return "killed by signal " + std::to_string(signal) + " (" + ::strsignal(signal) + ")";
}

std::string join_command(const std::vector<std::string>& argv) {
    std::string s;
    for (const auto& a : argv) s += (s.empty() ? "" : " ") + a;
    return s;
}

CommandResult run_command(const std::vector<std::string>& argv) {
    int p[2];
    if (::pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
    pid_t pid;
    try {
        pid = spawn(argv, p[1], false);
    } catch (...) {
        ::close(p[0]);
        ::close(p[1]);
        throw;
    }
    ::close(p[1]);
    CommandResult res;
    char buf[4096];
    for (;;) {
        const ssize_t n = ::read(p[0], buf, sizeof buf);
        if (n > 0) {
            res.output.append(buf, static_cast<std::size_t>(n));
            continue;
        }
        if (n < 0 && errno == EINTR) continue;
        break;
    }
    ::close(p[0]);
    int st = 0;
    while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    res.status = decode(st);
    return res;
}

std::string run_checked(const std::vector<std::string>& argv) {
    auto r = run_command(argv);
    if (!r.status.ok()) {
        std::string out = r.output;
        while (!out.empty() && out.back() == '\n') out.pop_back();
        throw std::runtime_error("'" + join_command(argv) + "' failed (" + r.status.text() + "): " + out);
    }
    return r.output;
}

Child::Child(std::string name, std::vector<std::string> argv, std::string log_path)
    : name_(std::move(name)), argv_(std::move(argv)), log_(std::move(log_path)) {}

Child::Child(Child&& o) noexcept
    : name_(std::move(o.name_)), argv_(std::move(o.argv_)), log_(std::move(o.log_)), pid_(o.pid_), status_(o.status_) {
    o.pid_ = -1;
}

Child::~Child() {
    if (pid_ > 0 && !poll()) {
        ::kill(pid_, SIGKILL);
        int st;
        ::waitpid(pid_, &st, 0);
    }
}

void Child::start() {
    const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw std::runtime_error("cannot write " + log_ + ": " + std::strerror(errno));
    try {
        pid_ = spawn(argv_, fd, true);
    } catch (...) {
        ::close(fd);
        throw;
    }
    ::close(fd);
}

std::optional<ExitStatus> Child::poll() {
    if (status_ || pid_ <= 0) return status_;
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) status_ = decode(st);
    return status_;
}

void Child::signal(int sig) {
    if (pid_ > 0 && !poll()) ::kill(pid_, sig);
}

void Child::queue_signal(int sig, int value) {
    if (pid_ <= 0 || poll()) return;
    sigval v{};
    v.sival_int = value;
    ::sigqueue(pid_, sig, v);
}

ExitStatus Child::stop(std::chrono::milliseconds grace) {
    if (pid_ <= 0) return {};
    if (auto s = poll()) return *s;
    ::kill(pid_, SIGTERM);
    const auto until = std::chrono::steady_clock::now() + grace;
    while (std::chrono::steady_clock::now() < until) {
        if (auto s = poll()) return *s;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ::kill(pid_, SIGKILL);
    int st = 0;
    while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
    }
    status_ = decode(st);
    return *status_;
}

std::string Child::log_tail(std::size_t lines) const {
    std::ifstream f(log_);
    std::deque<std::string> last;
    std::string line;
    while (std::getline(f, line)) {
        last.push_back(line);
        if (last.size() > lines) last.pop_front();
    }
    std::string s;
    for (const auto& l : last) s += l + "\n";
    return s;
}

}  // namespace vdc::hil
