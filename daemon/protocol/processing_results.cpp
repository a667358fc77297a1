// SPDX-License-Identifier: Apache-2.0
#include "daemon/protocol/processing_results.h"

namespace mvhsi::daemon::protocol {

using nlohmann::json;

namespace {

json numberOrNull(const json& from, const char* key) {
  if (!from.is_object() || !from.contains(key) || !from[key].is_number()) return nullptr;
  return from[key];
}

json roiEntry(const json& src, bool surface) {
  json r = {
      {"sto2_mean", numberOrNull(src, "mean_sto2")}, {"sto2_median", numberOrNull(src, "median_sto2")},
      {"sto2_sd", numberOrNull(src, "sd_sto2")},     {"thb_mean_uM_cm", numberOrNull(src, "mean_thb_uM_cm")},
      {"pixels", numberOrNull(src, "pixels")},       {"valid_pixels", numberOrNull(src, "valid_pixels")}};
  if (surface) {
    r["points"] = numberOrNull(src, "points");
    r["valid_points"] = numberOrNull(src, "valid_points");
    r["sto2_mean_points"] = numberOrNull(src, "mean_sto2_points");
    r["sto2_sd_points"] = numberOrNull(src, "sd_sto2_points");
  }
  return r;
}

}  // namespace

json roiSummary(const json& results) {
  json out = {{"rois", json::object()}, {"surface", nullptr}, {"registration", nullptr}};
  const json fusion = results.value("fusion", json::object());
  const bool fused = results.value("fused", false) && fusion.is_object() && !fusion.contains("skipped");
  if (results.contains("oximetry")) {
    json valid = roiEntry(results["oximetry"], false);
    valid["sto2_p05"] = numberOrNull(results["oximetry"], "p05_sto2");
    valid["sto2_p95"] = numberOrNull(results["oximetry"], "p95_sto2");
    valid["valid_fraction"] = numberOrNull(results["oximetry"], "valid_fraction");
    out["rois"]["valid"] = valid;
    // "valid" counts every pixel whose fit succeeded, the background too (the finger scene's black cloth
    // reads StO2 0 or 1 there); "tissue" is the tissue mask's summary, what kinetics are about.
    const json tissue = results["oximetry"].value("tissue", json());
    if (tissue.is_object()) {
      json t = roiEntry(tissue, false);
      t["sto2_p05"] = numberOrNull(tissue, "p05_sto2");
      t["sto2_p95"] = numberOrNull(tissue, "p95_sto2");
      out["rois"]["tissue"] = t;
    }
  }
  if (results.contains("regions") && results["regions"].is_array())
    for (const json& r : results["regions"])
      if (r.is_object() && r.contains("name") && r["name"].is_string())
        out["rois"][r["name"].get<std::string>()] = roiEntry(r, fused);
  if (fused)
    out["surface"] = {{"vertices", numberOrNull(fusion, "vertices")},
                      {"valid_vertices", numberOrNull(fusion, "valid_vertices")},
                      {"valid_fraction", numberOrNull(fusion, "valid_fraction")},
                      {"sto2_mean", numberOrNull(fusion, "mean_sto2")},
                      {"sto2_median", numberOrNull(fusion, "median_sto2")},
                      {"sto2_sd", numberOrNull(fusion, "sd_sto2")}};
  const json reg = results.value("registration", json::object());
  if (reg.is_object() && reg.contains("rms_px"))
    out["registration"] = {{"rms_px", numberOrNull(reg, "rms_px")},
                           {"inliers", numberOrNull(reg, "inliers")}};
  return out;
}

json regionsFile(const std::vector<Roi>& rois) {
  json list = json::array();
  for (const Roi& r : rois) {
    json poly = json::array();
    for (const auto& [x, y] : r.polygon) poly.push_back({x, y});
    list.push_back({{"name", r.name}, {"frame", r.frame}, {"polygon", poly}});
  }
  return {{"regions", list}};
}

}  // namespace mvhsi::daemon::protocol
