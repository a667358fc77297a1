// SPDX-License-Identifier: Apache-2.0
#include "protocol_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/oximetry/kinetics.h"
#include "html.h"

namespace mvhsi::ctl {

namespace {

using nlohmann::json;

struct StageSpan {
  std::string name;
  double start_s = 0, length_s = 0;  // protocol time
  json end;                          // its end document (planned/taken captures, lateness)
  bool resumable = true;
};

struct ReportData {
  json start = json::object();  // stays empty when the documents lack one (a damaged run)
  json stop = json::object();
  std::vector<StageSpan> stages;
  std::map<std::string, std::vector<oximetry::StO2Sample>> series;  // per ROI
  std::vector<std::string> log;          // prompts, acknowledgements, interruptions, warnings (text)
  std::vector<SurfaceCapture> surfaces;  // the captures reconstructed in 3-D
};

void addLog(ReportData& r, const json& d) {
  const std::string name = d.value("name", "");
  const json b = d.value("doc", json::object());
  const std::string t = fmt::format("{:.1f} s", d.value("time_s", 0.0));
  if (name == "prompt")
    r.log.push_back(t + " — prompt (" + b.value("stage", "") + "): " + b.value("text", ""));
  if (name == "ack")
    r.log.push_back(fmt::format("{} — acknowledged by {} ({}) after {:.1f} s", t, b.value("by", ""),
                                b.value("via", ""), b.value("waited_s", 0.0)));
  if (name == "interruption")
    r.log.push_back(t + " — " + b.value("kind", "") + (b.contains("by") ? " by " + b.value("by", "") : "") +
                    ": " + b.value("reason", b.value("detail", b.value("suspender", ""))));
  if (name == "warning") r.log.push_back(t + " — warning: " + b.value("message", ""));
}

SurfaceCapture surfaceCapture(const json& update, double t_s) {
  SurfaceCapture c{update.value("capture_id", ""), t_s, std::nullopt};
  const json rois = update.value("rois", json::object());
  for (const char* roi : {"valid", "tissue"})
    if (rois.contains(roi) && rois[roi].is_object() && rois[roi].value("sto2_mean", json()).is_number())
      c.tissue_sto2_pct = 100 * rois[roi]["sto2_mean"].get<double>();
  return c;
}

ReportData collect(const std::vector<json>& documents) {
  ReportData r;
  std::map<uint64_t, double> sweep_middle;  // event seq → its sweep_middle_offset_s
  for (const json& d : documents) {
    const std::string name = d.value("name", "");
    const json b = d.value("doc", json::object());
    if (name == "start") r.start = b;
    if (name == "stop") r.stop = b;
    if (name == "stage" && b.value("phase", "") == "start")
      r.stages.push_back(
          {b.value("stage", ""), b.value("protocol_time_s", 0.0), 0, json(), b.value("resumable", true)});
    if (name == "stage" && b.value("phase", "") == "end")
      for (auto& s : r.stages)
        if (s.name == b.value("stage", "")) {
          s.length_s = b.value("active_s", 0.0);
          s.end = b;
        }
    // A capture's StO2 stands for the middle of its spectral sweep (its event says how far after its start),
    // not for its start: five bands take seconds while StO2 may change percent per second.
    if (name == "event" && b.value("sweep_middle_offset_s", json()).is_number())
      sweep_middle[d.value("seq", uint64_t{0})] = b["sweep_middle_offset_s"].get<double>();
    if (name == "event_update") {
      const auto mid = sweep_middle.find(b.value("event_seq", uint64_t{0}));
      const double t_s = b.value("protocol_time_s", 0.0) + (mid == sweep_middle.end() ? 0.0 : mid->second);
      const json rois = b.value("rois", json::object());
      for (const auto& [roi, v] : rois.items())
        if (v.is_object() && v.value("sto2_mean", json()).is_number())
          r.series[roi].push_back({t_s, 100 * v["sto2_mean"].get<double>()});
      if (b.value("surface", json()).is_object()) r.surfaces.push_back(surfaceCapture(b, t_s));
    }
    addLog(r, d);
  }
  for (auto& [roi, s] : r.series)
    std::sort(s.begin(), s.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  std::stable_sort(r.surfaces.begin(), r.surfaces.end(),
                   [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  return r;
}

// The occlusion: the stage named so, else the first stage that cannot be resumed; the release is where
// the stage after it starts.
std::optional<oximetry::OcclusionPhases> phases(const ReportData& r) {
  auto it =
      std::find_if(r.stages.begin(), r.stages.end(), [](const auto& s) { return s.name == "occlusion"; });
  if (it == r.stages.end())
    it = std::find_if(r.stages.begin(), r.stages.end(), [](const auto& s) { return !s.resumable; });
  if (it == r.stages.end()) return std::nullopt;
  return oximetry::OcclusionPhases{it->start_s, it->start_s + it->length_s};
}

constexpr const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf"};

std::string plot(const ReportData& r) {
  constexpr double W = 860, H = 380, L = 60, R = 20, T = 20, B = 50;
  double tmax = 1, lo = 100, hi = 0;
  for (const auto& s : r.stages) tmax = std::max(tmax, s.start_s + s.length_s);
  for (const auto& [roi, s] : r.series)
    for (const auto& x : s) {
      tmax = std::max(tmax, x.t_s);
      lo = std::min(lo, x.sto2_pct);
      hi = std::max(hi, x.sto2_pct);
    }
  if (lo > hi) lo = 0, hi = 100;
  lo = std::floor(lo / 10) * 10 - 5;
  hi = std::ceil(hi / 10) * 10 + 5;
  auto X = [&](double t) { return L + (W - L - R) * t / tmax; };
  auto Y = [&](double v) { return T + (H - T - B) * (hi - v) / (hi - lo); };
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      W, H, W, H);
  for (size_t i = 0; i < r.stages.size(); ++i) {
    const StageSpan& s = r.stages[i];
    if (s.length_s <= 0) continue;
    svg += fmt::format("<rect x=\"{:.1f}\" y=\"{}\" width=\"{:.1f}\" height=\"{}\" fill=\"{}\"/>\n",
                       X(s.start_s), T, X(s.start_s + s.length_s) - X(s.start_s), H - T - B,
                       i % 2 ? "#eef3fa" : "#f7f7f7");
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{}\" fill=\"#555\">{}</text>\n", X(s.start_s) + 4, T + 14,
                       htmlEscape(s.name));
  }
  for (double v = lo; v <= hi + 1e-9; v += 10)
    svg += fmt::format(
        "<line x1=\"{}\" x2=\"{}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#ddd\"/><text x=\"{}\" "
        "y=\"{:.1f}\" text-anchor=\"end\">{:g}</text>\n",
        L, W - R, Y(v), Y(v), L - 6, Y(v) + 4, v);
  const double step = tmax > 600 ? 120 : tmax > 120 ? 60 : 10;
  for (double t = 0; t <= tmax + 1e-9; t += step)
    svg +=
        fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{:g}</text>\n", X(t), H - B + 18, t);
  svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">protocol time (s)</text>\n", (W + L) / 2,
                     H - 10);
  svg += fmt::format(
      "<text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">StO2 (%)"
      "</text>\n",
      (H - B + T) / 2, (H - B + T) / 2);
  size_t c = 0;
  for (const auto& [roi, s] : r.series) {
    const char* colour = kColours[c++ % std::size(kColours)];
    std::string pts;
    for (const auto& x : s) pts += fmt::format("{:.1f},{:.1f} ", X(x.t_s), Y(x.sto2_pct));
    svg += fmt::format("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\" points=\"{}\"/>\n", colour,
                       pts);
    for (const auto& x : s)
      svg += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.5\" fill=\"{}\"/>\n", X(x.t_s),
                         Y(x.sto2_pct), colour);
    svg += fmt::format("<text x=\"{}\" y=\"{}\" fill=\"{}\">{}</text>\n", W - R - 120, T + 30 + 14 * c,
                       colour, htmlEscape(roi));
  }
  return svg + "</svg>\n";
}

std::string cell(const json& v) { return v.is_number() ? fmt::format("{:.2f}", v.get<double>()) : "–"; }

std::string kineticsTable(const json& rois) {
  if (rois.empty()) return "<p>No processed StO2 values: no kinetics.</p>\n";
  std::string h = "<table><tr><th>figure</th>";
  for (const auto& [roi, k] : rois.items()) h += "<th>" + htmlEscape(roi) + "</th>";
  h += "</tr>\n";
  for (const auto& [key, v] : rois.begin()->items()) {
    if (key == "series") continue;
    h += "<tr><td>" + htmlEscape(key) + "</td>";
    for (const auto& [roi, k] : rois.items()) h += "<td>" + cell(k.value(key, json())) + "</td>";
    h += "</tr>\n";
  }
  return h + "</table>\n";
}

std::string stagesTable(const ReportData& r) {
  std::string h =
      "<table><tr><th>stage</th><th>start (s)</th><th>length (s)</th><th>captures planned</th><th>taken</th>"
      "<th>slots missed</th><th>max late (s)</th><th>mean interval (s)</th></tr>\n";
  for (const auto& s : r.stages)
    h += fmt::format(
        "<tr><td>{}</td><td>{:.1f}</td><td>{:.1f}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td></tr>\n",
        htmlEscape(s.name), s.start_s, s.length_s, s.end.value("captures_planned", json("–")).dump(),
        s.end.value("captures", 0), s.end.value("slots_missed", 0), cell(s.end.value("late_max_s", json())),
        cell(s.end.value("interval_mean_s", json())));
  return h + "</table>\n";
}

std::string figureList(const std::vector<std::pair<std::string, std::string>>& pngs) {
  std::string s;
  for (const auto& [name, bytes] : pngs) s += ", " + name;
  return s;
}

}  // namespace

SurfacePlan runSurfacePlan(const std::vector<json>& documents) {
  const ReportData r = collect(documents);
  return surfacePlan(r.surfaces, phases(r));
}

RunReport buildRunReport(const std::vector<json>& documents, const SurfaceMap& surfaces) {
  const ReportData r = collect(documents);
  const auto ph = phases(r);
  SurfaceReport surface = surfaceReport(surfacePlan(r.surfaces, ph), surfaces, ph);
  json rois = json::object();
  for (const auto& [roi, s] : r.series) {
    json k = ph ? oximetry::toJson(oximetry::occlusionKinetics(s, *ph)) : json{{"samples", s.size()}};
    json series = json::array();
    for (const auto& x : s) series.push_back({{"t_s", x.t_s}, {"sto2_pct", x.sto2_pct}});
    k["series"] = series;
    rois[roi] = k;
  }
  RunReport out;
  const json protocol = r.start.value("protocol", json::object());
  out.kinetics = {
      {"schema", "mvhsi.kinetics/1"},
      {"run_id", documents.empty() ? "" : documents.front().value("run_id", "")},
      {"protocol", protocol.value("name", "")},
      {"subject_id", r.start.value("subject_id", "")},
      {"exit_status", r.stop.value("exit_status", "")},
      {"phases",
       ph ? json{{"occlusion_start_s", ph->occlusion_start_s}, {"release_s", ph->release_s}} : json(nullptr)},
      {"rois", rois},
      {"vertices", surface.vertices}};
  out.svg = plot(r);
  out.pngs = std::move(surface.pngs);
  out.vertex_kinetics = std::move(surface.vertex_kinetics);
  std::string log;
  for (const auto& l : r.log) log += "<li>" + htmlEscape(l) + "</li>\n";
  out.html = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Run "
      "{0}</title>\n<style>body{{font-"
      "family:sans-serif;margin:2em;max-width:960px}}table{{border-collapse:collapse;margin:1em "
      "0}}td,th{{border:1px "
      "solid #ccc;padding:3px "
      "8px;text-align:right}}th:first-child,td:first-child{{text-align:left}}</style></head>"
      "<body>\n<h1>{1} — run {0}</h1>\n<p>Subject {2}, session {3}, operator {4}. Exit status "
      "<b>{5}</b>{6}.</p>\n"
      "<h2>StO2 over time</h2>\n{7}<h2>Kinetics</h2>\n{8}<h2>3-D</h2>\n{11}"
      "<h2>Captures per stage (planned vs taken)</h2>\n{9}"
      "<h2>Prompts and interruptions</h2>\n<ul>\n{10}</ul>\n<p>Figures: sto2.svg{12}; data: "
      "kinetics.json{13}.</p>\n"
      "</body></html>\n",
      htmlEscape(out.kinetics["run_id"].get<std::string>()),
      htmlEscape(protocol.value("title", protocol.value("name", ""))),
      htmlEscape(r.start.value("subject_id", "")), htmlEscape(r.start.value("session_id", "")),
      htmlEscape(r.start.value("operator", "")), htmlEscape(r.stop.value("exit_status", "running")),
      r.stop.value("reason", "").empty() ? "" : " (" + htmlEscape(r.stop.value("reason", "")) + ")", out.svg,
      kineticsTable(rois), stagesTable(r), log, surface.html, figureList(out.pngs),
      out.vertex_kinetics ? ", vertex_kinetics.ply" : "");
  return out;
}

}  // namespace mvhsi::ctl
