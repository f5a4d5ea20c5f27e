#include "csv_table.hpp"

#include <fstream>
#include <stdexcept>

#include "vdcbus/support/number_field.hpp"

namespace vdc::hil {

CsvTable CsvTable::read(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error(path + ": cannot be read");
    CsvTable t;
    t.path_ = path;
    std::string line;
    if (!std::getline(f, line)) throw std::runtime_error(path + ": empty (no header line)");
    const auto header = support::split_csv_line(line);
    for (std::size_t i = 0; i < header.size(); ++i) {
        std::string name(header[i]);
        while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
        while (!name.empty() && name.front() == ' ') name.erase(name.begin());
        t.index_[name] = i;
    }
    for (std::size_t no = 2; std::getline(f, line); ++no) {
        if (line.empty() || line == "\r") continue;
        std::vector<double> row = support::parse_csv_numbers(line, path, no);
        if (row.size() != header.size())
            throw std::runtime_error(path + ":" + std::to_string(no) + ": " + std::to_string(row.size()) +
                                     " fields, the header has " + std::to_string(header.size()));
        t.rows_.push_back(std::move(row));
    }
    return t;
}

std::optional<std::size_t> CsvTable::find(const std::string& name) const {
    const auto it = index_.find(name);
    if (it == index_.end()) return std::nullopt;
    return it->second;
}

std::size_t CsvTable::column(const std::string& name) const {
    if (const auto c = find(name)) return *c;
    throw std::runtime_error(path_ + " has no column " + name);
}

}  // namespace vdc::hil
