// What the tests that run vdc-moduled as a process share: a veth pair to put it on, the
// process itself (posix_spawn, stop with SIGTERM, killed if the test ends first), and the
// test's side of the bus (raw Ethernet through EthTransport, frames padded as Ethernet pads).
// Needs root (veth, AF_PACKET); the tests fail, not skip, without it.
#pragma once
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/message.hpp"
#include "vdcbus/rt/clock.hpp"

extern char** environ;

namespace vdc::test {

// `prefix` + pid + `tag` + a/b: unique per test process, at most 15 characters.
struct VethPair {
    std::string a, b;
    bool ok = false;
    explicit VethPair(const std::string& prefix, const std::string& tag = "") {
        const std::string id = std::to_string(::getpid() % 100000) + tag;
        a = prefix + id + "a";
        b = prefix + id + "b";
        std::system(("ip link del " + a + " 2>/dev/null").c_str());  // debris of an earlier run
        ok = std::system(("ip link add " + a + " type veth peer name " + b + " && ip link set " + a +
                          " up && ip link set " + b + " up").c_str()) == 0;
    }
    ~VethPair() { std::system(("ip link del " + a + " 2>/dev/null").c_str()); }
};

struct Daemon {
    pid_t pid = -1;
    // stderr_file: where the daemon's stderr goes (empty: this test's stderr).
    explicit Daemon(const std::vector<std::string>& args, const std::string& stderr_file = "") {
        std::vector<char*> argv;
        for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
        argv.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        if (!stderr_file.empty())
            posix_spawn_file_actions_addopen(&fa, 2, stderr_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
        posix_spawn_file_actions_destroy(&fa);
    }
    // The exit status once it ends by itself (-1 if it is still running after `ms`).
    int wait_exit(int ms) {
        for (int i = 0; i < ms && pid > 0; ++i) {
            int st = 0;
            if (::waitpid(pid, &st, WNOHANG) == pid) {
                pid = -1;
                return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        return -1;
    }
    int stop() {
        if (pid <= 0) return -1;
        ::kill(pid, SIGTERM);
        int st = 0;
        ::waitpid(pid, &st, 0);
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    ~Daemon() {
        if (pid > 0) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, nullptr, 0);
        }
    }
};

struct Bus {
    drv::EthTransport eth;
    proto::ProtocolConfig cfg;
    std::array<std::uint8_t, 1600> tx{}, rx{};
    explicit Bus(const drv::EthConfig& c) : eth(c) { cfg.profile = proto::Profile::full32; }
    void send(const drv::MacAddress& dst, const proto::Encoded& e) {
        ASSERT_TRUE(e.ok());
        const std::size_t len = std::max(e.length, proto::kEthMinPayload);
        std::fill(tx.begin() + static_cast<std::ptrdiff_t>(e.length), tx.begin() + static_cast<std::ptrdiff_t>(len), 0);
        ASSERT_EQ(eth.send({dst, 0}, {tx.data(), len}), drv::Status::ok);
    }
    // Next message of `type` within `ms`; its source in `from`.
    std::span<const std::uint8_t> wait_for(proto::MsgType type, int ms, drv::Address* from = nullptr) {
        const drv::MonoNs deadline = rt::now_ns() + ms * 1'000'000LL;
        drv::Received r;
        while (eth.receive(rx, deadline, r) == drv::Status::ok) {
            const auto m = proto::decode_message({rx.data(), r.length});
            if (m.ok() && m.value.header.type == type) {
                if (from) *from = r.source;
                return {rx.data(), r.length};
            }
        }
        return {};
    }
};

}  // namespace vdc::test
