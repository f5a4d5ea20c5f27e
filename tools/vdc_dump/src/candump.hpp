// candump log files (can-utils: `candump -l`, or `candump -L` on stdout): one frame a line,
//
//     (1702745000.123456) vcan0 123#DEADBEEF         classic CAN, 3 hex digits: 11-bit id
//     (1702745000.123456) vcan0 12345678#00          8 hex digits: 29-bit id (or an error frame)
//     (1702745000.123456) vcan0 123#R                remote frame (optionally R and the DLC)
//     (1702745000.123456) vcan0 123##1DEADBEEF       CAN FD: the digit after ## is the flags
//                                                    nibble (BRS 1, ESI 2), then the data
//
// Data bytes may be separated by '.', a classic frame may end with _X (a DLC of 9-F for 8
// bytes), and newer candump versions may append the direction T or R. The parser is the only
// one of this format in the project; a line it cannot read is an error with file and line.
#pragma once
#include <cstdint>
#include <fstream>
#include <string>
#include <string_view>

#include "can_link.hpp"

namespace vdc::dump {

// One line (without the newline). True with `out`; false with `why`: what was expected.
bool parse_candump_line(std::string_view line, CanRecord& out, std::string& why);

class CandumpReader {
public:
    enum class Next { record, end, error };
    // Check ok() after construction (error() says why not).
    explicit CandumpReader(const std::string& path);
    bool ok() const { return error_.empty(); }
    Next next(CanRecord& out);  // skips empty lines
    const std::string& error() const { return error_; }  // "FILE:LINE: ..." after Next::error

private:
    std::string path_;
    std::ifstream in_;
    long line_no_ = 0;
    std::string error_;
};

}  // namespace vdc::dump
