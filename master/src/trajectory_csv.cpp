// Start-up I/O: the CSV trajectory file (t, q_1..q_n per row), read with support::parse_csv_numbers.
#include <algorithm>
#include <fstream>
#include <stdexcept>

#include "vdcbus/master/trajectory.hpp"
#include "vdcbus/support/number_field.hpp"

namespace vdc::master {

TrajectoryTable load_trajectory_csv(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot open the trajectory file");
    TrajectoryTable tb;
    tb.source = path;
    std::string line;
    std::size_t lineno = 0, cols = 0;
    bool header_allowed = true;
    while (std::getline(in, line)) {
        ++lineno;
        if (line.empty() || line[0] == '#') continue;
        const auto fields = support::split_csv_line(line);
        // A header is a first line with no field that starts like a number; any other line is a
        // row and must be finite numbers throughout (a NaN set-point must never reach the law).
        const bool header = std::none_of(fields.begin(), fields.end(), support::looks_numeric);
        if (header && header_allowed) {
            header_allowed = false;
            continue;
        }
        if (header)
            throw std::runtime_error(path + ":" + std::to_string(lineno) + ": not a row of numbers (t,q_1,...,q_n)");
        const std::vector<double> row = support::parse_csv_numbers(line, path, lineno);
        header_allowed = false;
        if (row.size() < 2)
            throw std::runtime_error(path + ":" + std::to_string(lineno) + ": needs t and at least one joint column");
        if (cols == 0) {
            cols = row.size();
            tb.q.assign(cols - 1, {});
        } else if (row.size() != cols) {
            throw std::runtime_error(path + ":" + std::to_string(lineno) + ": has " + std::to_string(row.size()) +
                                     " columns, the first row had " + std::to_string(cols));
        }
        if (!tb.t.empty() && !(row[0] > tb.t.back()))
            throw std::runtime_error(path + ":" + std::to_string(lineno) + ": t must increase strictly");
        tb.t.push_back(row[0]);
        for (std::size_t j = 1; j < cols; ++j) tb.q[j - 1].push_back(row[j]);
    }
    if (tb.t.size() < 2) throw std::runtime_error(path + ": needs at least 2 rows of t,q_1,...,q_n");
    return tb;
}

}  // namespace vdc::master
