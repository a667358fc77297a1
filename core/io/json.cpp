// SPDX-License-Identifier: Apache-2.0
#include "core/io/json.h"

#include "core/base/atomic_file.h"

namespace mvhsi::io {

StatusOr<nlohmann::json> readJson(const std::filesystem::path& path) {
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
}

Status writeJson(const std::filesystem::path& path, const nlohmann::json& value, int indent) {
  std::string text;
  try {
    text = value.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(fmt::format("{}: cannot serialise JSON: {}", path.string(), e.what()));
  }
  return writeFileAtomic(path, text);
}

nlohmann::json matToJson(const cv::Mat& m) {
  cv::Mat d;
  m.reshape(1).convertTo(d, CV_64F);
  if (d.rows == 1 || d.cols == 1) {
    nlohmann::json a = nlohmann::json::array();
    for (int i = 0; i < static_cast<int>(d.total()); ++i) a.push_back(d.at<double>(i));
    return a;
  }
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < d.rows; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < d.cols; ++c) row.push_back(d.at<double>(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

StatusOr<cv::Mat> jsonToMat(const nlohmann::json& value, std::string_view what, int rows, int cols) {
  auto bad = [&](std::string_view why) {
    return absl::InvalidArgumentError(fmt::format("{}: {}", what, why));
  };
  if (!value.is_array() || value.empty()) return bad("expected a non-empty numeric array");
  std::vector<double> flat;
  int r = 0, c = 0;
  if (value[0].is_array()) {
    r = static_cast<int>(value.size());
    c = static_cast<int>(value[0].size());
    for (const auto& row : value) {
      if (!row.is_array() || static_cast<int>(row.size()) != c) return bad("rows of different lengths");
      for (const auto& x : row) {
        if (!x.is_number()) return bad("a non-numeric entry");
        flat.push_back(x.get<double>());
      }
    }
  } else {
    for (const auto& x : value) {
      if (!x.is_number()) return bad("a non-numeric entry");
      flat.push_back(x.get<double>());
    }
    r = static_cast<int>(flat.size());
    c = 1;
  }
  if (rows > 0 && cols > 0) {
    if (static_cast<int>(flat.size()) != rows * cols)
      return bad(fmt::format("expected {}×{} = {} numbers, got {}", rows, cols, rows * cols, flat.size()));
    r = rows;
    c = cols;
  }
  cv::Mat m(r, c, CV_64F);
  std::copy(flat.begin(), flat.end(), m.ptr<double>());
  return m;
}

}  // namespace mvhsi::io
