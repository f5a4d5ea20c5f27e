// The wire format of --trajectory stream:SOCKET, version 1 (docs/streaming.md): text lines
// over a Unix-domain stream socket. Pure: parsing and formatting only; the socket thread
// (stream_server.hpp) and the client library (vdcbus/stream/stream_client.hpp) both use it.
//
//   client → master   VDCSTREAM 1
//                     SP <seq> <t> <q_1> <qd_1> <qdd_1> ... <q_n> <qd_n> <qdd_n>
//                     BYE
//   master → client   VDCSTREAM 1 joints <n> rate <hz> timeout <s> max_step <rad>
//                         max_velocity_step <rad/s> max_acceleration <rad/s²>
//                     LIMIT <k> <q_min> <q_max> <v_max> <a_max>      (k = 1..n)
//                     STATE <mode> <t> [<q_1> ... <q_n>]
//                     ACK <seq> | SKIP <seq> | REJECT <seq> <reason...>
//                     ERROR <reason...>                              (then the master closes)
#pragma once
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "vdcbus/master/stream_setpoint.hpp"

namespace vdc::master {

constexpr int kStreamVersion = 1;
constexpr std::string_view kStreamMagic = "VDCSTREAM";
// A longer line is an error (64 joints × 3 numbers of 25 characters fit in 5 KiB).
constexpr std::size_t kMaxStreamLine = 16 * 1024;

// The client's first line: its version, or why it is not one ("expected 'VDCSTREAM 1'").
struct HelloResult {
    int version = 0;
    std::string error;
};
HelloResult parse_hello(std::string_view line);

// One line after the hello.
enum class LineKind { setpoint, bye, error };
struct ParsedLine {
    LineKind kind = LineKind::error;
    StreamSetpoint setpoint;  // setpoint (client and n filled in)
    std::string error;        // error: what is wrong (starts with "parse: ")
    bool has_seq = false;     // error: whether setpoint.seq could be read (REJECT <seq>, else REJECT -)
};
// `n` joints are expected.
ParsedLine parse_line(std::string_view line, std::size_t n);

std::string format_setpoint(const StreamSetpoint& sp);
std::string format_hello_reply(std::size_t n, double rate_hz, const StreamOptions& o);
std::string format_limit(std::size_t k, const StreamJointLimits& l);  // k 1-based
std::string format_notice(const StreamNotice& n);                      // ACK/SKIP/REJECT/STATE

// The master's lines, as a client reads them.
struct ServerLine {
    enum Kind { hello, limit, state, ack, skip, reject, error, unknown } kind = unknown;
    std::vector<double> numbers;  // hello: n, rate, timeout, max_step, max_velocity_step, max_acceleration;
                                  // limit: k, q_min, q_max, v_max, a_max; state: t, q...
    std::uint64_t seq = 0;        // ack, skip, reject (0 for "REJECT -")
    std::string text;             // reject, error: the reason; state: the mode
};
ServerLine parse_server_line(std::string_view line);

}  // namespace vdc::master
