// A numeric CSV file with a header line (the master's --log, the arm's --log), read into
// columns found by name. Every data field goes through the project's one number reader
// (support::parse_csv_numbers): a row that is not all finite numbers is an error naming the file,
// line and column.
#pragma once
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace vdc::hil {

class CsvTable {
public:
    // Throws std::runtime_error naming the file if it cannot be read, has no header, or a row
    // has another field count than the header.
    static CsvTable read(const std::string& path);

    const std::string& path() const noexcept { return path_; }
    std::size_t rows() const noexcept { return rows_.size(); }
    bool has(const std::string& column) const { return index_.count(column) != 0; }
    // The column's 0-based index; throws std::runtime_error "<file> has no column <name>".
    std::size_t column(const std::string& name) const;
    std::optional<std::size_t> find(const std::string& name) const;
    double at(std::size_t row, std::size_t column) const { return rows_[row][column]; }
    const std::vector<double>& row(std::size_t r) const { return rows_[r]; }

private:
    std::string path_;
    std::map<std::string, std::size_t> index_;
    std::vector<std::vector<double>> rows_;
};

}  // namespace vdc::hil
