// Start-up I/O: the CSV trajectory file (t, q_1..q_n per row).
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "vdcbus/master/trajectory.hpp"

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
        std::vector<double> row;
        std::stringstream ss(line);
        std::string cell;
        bool numeric = true;
        while (std::getline(ss, cell, ',')) {
            try {
                std::size_t used = 0;
                row.push_back(std::stod(cell, &used));
                if (cell.find_first_not_of(" \t\r", used) != std::string::npos) numeric = false;
            } catch (const std::exception&) {
                numeric = false;
            }
        }
        if (!numeric) {
            if (header_allowed) {
                header_allowed = false;
                continue;
            }
            throw std::runtime_error(path + ":" + std::to_string(lineno) + ": not a row of numbers (t,q_1,...,q_n)");
        }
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
