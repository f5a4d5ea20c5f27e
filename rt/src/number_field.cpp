#include "vdcbus/support/number_field.hpp"

#include <charconv>
#include <cmath>

namespace vdc::support {
namespace {

std::string_view trim(std::string_view s) noexcept {
    const auto first = s.find_first_not_of(" \t\r");
    if (first == std::string_view::npos) return {};
    return s.substr(first, s.find_last_not_of(" \t\r") - first + 1);
}

}  // namespace

std::optional<double> to_finite_double(std::string_view field) noexcept {
    std::string_view s = trim(field);
    if (!s.empty() && s.front() == '+') {
        s.remove_prefix(1);  // from_chars refuses a '+'; accept one, but not "+-1"
        if (!s.empty() && s.front() == '-') return std::nullopt;
    }
    if (s.empty()) return std::nullopt;
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    // result_out_of_range: 1e999 (or a denormal underflow) is refused rather than clamped.
    if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

bool looks_numeric(std::string_view field) noexcept {
    std::string_view s = trim(field);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    double v = 0.0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ptr != s.data();  // consumed something: a number (nan and inf included), maybe with junk after it
}

double parse_finite_double(std::string_view field, std::string_view file, std::size_t line, std::size_t column) {
    if (const auto v = to_finite_double(field)) return *v;
    throw NumberFieldError(std::string(file) + ":" + std::to_string(line) + ": column " + std::to_string(column) +
                           ": '" + std::string(trim(field)) + "' is not a finite number (expected " +
                           std::string(kFiniteNumberForm) + ")");
}

std::vector<std::string_view> split_csv_line(std::string_view line) {
    std::vector<std::string_view> fields;
    std::size_t start = 0;
    while (true) {
        const auto comma = line.find(',', start);
        fields.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
        if (comma == std::string_view::npos) break;
        start = comma + 1;
    }
    return fields;
}

std::vector<double> parse_csv_numbers(std::string_view line, std::string_view file, std::size_t line_no) {
    const auto fields = split_csv_line(line);
    std::vector<double> values;
    values.reserve(fields.size());
    for (std::size_t c = 0; c < fields.size(); ++c) values.push_back(parse_finite_double(fields[c], file, line_no, c + 1));
    return values;
}

}  // namespace vdc::support
