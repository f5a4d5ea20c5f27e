// The one reader of numbers in text files (CSV trajectories, state tables, command-line
// fields): std::from_chars on the whole field, finite values only. NaN or ±inf read from a
// file would otherwise reach a control law as a set-point.
#pragma once
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace vdc::support {

// What every error names as the allowed form.
inline constexpr std::string_view kFiniteNumberForm =
    "a finite decimal number such as 0.5, -2 or 1.5e-3 (no nan, inf, hex or trailing characters)";

// Spaces, tabs and a CR around the field are ignored; a leading '+' is accepted. Anything else
// that is not one whole finite double (empty, "nan", "inf", "1e999", "1.5x", "0x10") is nullopt.
std::optional<double> to_finite_double(std::string_view field) noexcept;

// True if the field begins like a number, finite or not ("nan", "inf", "-1", "2x"): a line with
// no such field is a header, a line with one is a data row and must parse.
bool looks_numeric(std::string_view field) noexcept;

struct NumberFieldError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// to_finite_double, or a NumberFieldError
//   "FILE:LINE: column COLUMN: 'FIELD' is not a finite number (expected <kFiniteNumberForm>)".
double parse_finite_double(std::string_view field, std::string_view file, std::size_t line, std::size_t column);

// One CSV line of comma-separated finite numbers (a trailing comma is an empty last field, an
// error). Columns count from 1.
std::vector<double> parse_csv_numbers(std::string_view line, std::string_view file, std::size_t line_no);

// The fields of one CSV line, split at commas, untrimmed.
std::vector<std::string_view> split_csv_line(std::string_view line);

}  // namespace vdc::support
