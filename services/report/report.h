// Human and machine-readable renderings of simulation results, shared by quadsim and tunectl.
#pragma once

#include <string>
#include <vector>

#include "common/json_writer.h"
#include "quadsim/evaluate.h"

namespace report {

// The metrics and step segments as a JSON object (the stability analysis: stability_report.h) (written into `w`).
void WriteDetailedJson(common::JsonWriter& w, const quadsim::DetailedResult& r);
// The same as aligned text tables.
std::string DetailedTable(const quadsim::DetailedResult& r);
// Time series as CSV: t, reference, 12 states, applied (ft, tau), rotor speeds. Every `every`-th row.
void WriteTraceCsv(const std::string& path, const std::vector<quadsim::TraceRow>& trace, int every);
// Numbers separated by commas, spaces or newlines; '#' starts a comment. Throws
// std::invalid_argument naming the token that is not a number.
std::vector<double> ParseNumberList(const std::string& text, const std::string& origin);
// A parameter file in the form quadsim reads: a comment naming each value, then the values (the
// free ones, or all 72 when the space fixes or frees parameters of its preset).
std::string ParameterFile(const quadsim::TuningSpace& space, const std::vector<double>& free);

}  // namespace report

namespace report {
// Reference and response of x, y, z and the attitude over time, as an SVG picture.
std::string TrajectorySvg(const std::vector<quadsim::TraceRow>& trace, const std::string& title);
}  // namespace report
