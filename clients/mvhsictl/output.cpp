// SPDX-License-Identifier: Apache-2.0
#include "output.h"

#include <fmt/format.h>
#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

namespace mvhsi::ctl {

std::string toJson(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

std::string humanBytes(uint64_t b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = double(b);
  int u = 0;
  while (v >= 1024 && u < 4) {
    v /= 1024;
    ++u;
  }
  return u == 0 ? fmt::format("{} B", b) : fmt::format("{:.1f} {}", v, units[u]);
}

std::string valueText(const v1::PropertyValue& v) {
  switch (v.value_case()) {
    case v1::PropertyValue::kBoolValue:
      return v.bool_value() ? "true" : "false";
    case v1::PropertyValue::kIntValue:
      return std::to_string(v.int_value());
    case v1::PropertyValue::kDoubleValue:
      return fmt::format("{:g}", v.double_value());
    case v1::PropertyValue::kStringValue:
      return v.string_value();
    default:
      return "?";
  }
}

void printStatus(const v1::DaemonStatus& s) {
  std::cout << fmt::format("mvhsid {} ({}) on {}, up {:.0f} s\n", s.version(), s.git(), s.listen(),
                           s.uptime_s());
  std::cout << fmt::format("rig       {}{}\n", s.rig_name(),
                           s.simulated() ? " (simulated, renderer " + s.renderer() + ")" : "");
  std::cout << fmt::format("state     {}", s.state());
  if (!s.capture_id().empty())
    std::cout << fmt::format(": capture {} step {}/{} {}", s.capture_id(), s.step() + 1, s.total_steps(),
                             s.step_message());
  std::cout << "\n";
  if (!s.run_id().empty())
    std::cout << fmt::format("run       {} holds the rig (mvhsictl protocol show {})\n", s.run_id(),
                             s.run_id());
  if (!s.processing_capture_id().empty())
    std::cout << fmt::format("process   {} {} {:.0f}%\n", s.processing_capture_id(), s.processing_stage(),
                             100 * s.processing_fraction());
  if (s.processing_queued() > 0)
    std::cout << fmt::format("queued    {} capture(s) to process\n", s.processing_queued());
  std::cout << fmt::format("data      {} ({} free, {} captures)\n", s.data_root(), humanBytes(s.free_bytes()),
                           s.captures());
  std::string devs;
  for (const auto& d : s.devices()) devs += (devs.empty() ? "" : ", ") + d.role() + " " + d.state();
  std::cout << "devices   " << devs << "\n";
  if (!s.last_capture_id().empty())
    std::cout << fmt::format("last      {} {}\n", s.last_capture_id(), s.last_capture_state());
  if (!s.last_error().empty()) std::cout << "error     " << s.last_error() << "\n";
}

namespace {

std::string_view connectionText(v1::ConnectionState c) {
  switch (c) {
    case v1::CONNECTION_STATE_CONNECTING:
      return "connecting";
    case v1::CONNECTION_STATE_CONNECTED:
      return "connected";
    case v1::CONNECTION_STATE_LOST:
      return "lost";
    case v1::CONNECTION_STATE_CLOSED:
      return "closed";
    default:
      return "?";
  }
}

// "frames 12, missing_packets 3": the link's counters, in name order.
std::string transportText(const v1::Device& d) {
  std::map<std::string, int64_t> sorted(d.transport().begin(), d.transport().end());
  std::string out;
  for (const auto& [name, value] : sorted)
    out += fmt::format("{}{} {}", out.empty() ? "" : ", ", name, value);
  return out;
}

// Why a device is not connected and when it is tried again.
std::string connectionDetail(const v1::Device& d) {
  if (d.connection() == v1::CONNECTION_STATE_CONNECTED || d.last_error().empty()) return "";
  return fmt::format(" ({}; attempt {} in {:.0f} s)", d.last_error(), d.reconnect_attempts() + 1,
                     d.next_attempt_in_s());
}

}  // namespace

void printDevices(const v1::ListDevicesResponse& r) {
  std::cout << fmt::format("{:<8} {:<15} {:<8} {:<13} {:<11} {}\n", "ROLE", "KIND", "BACKEND", "STATE",
                           "CONNECTION", "MODEL");
  for (const auto& d : r.devices()) {
    std::cout << fmt::format("{:<8} {:<15} {:<8} {:<13} {:<11} {}{}\n", d.role(), d.kind(), d.backend(),
                             d.state() + (d.in_use() ? "*" : ""), connectionText(d.connection()), d.model(),
                             connectionDetail(d));
    if (!d.transport().empty()) std::cout << fmt::format("{:<8} link: {}\n", "", transportText(d));
  }
}

void printDevice(const v1::Device& d) {
  std::cout << fmt::format("{} ({}, {}): {}  serial {}  firmware {}  state {}  {}{}\n", d.role(), d.kind(),
                           d.backend(), d.model(), d.serial(), d.firmware(), d.state(),
                           connectionText(d.connection()), connectionDetail(d));
  if (!d.transport().empty()) std::cout << "  link: " << transportText(d) << "\n";
  for (const auto& p : d.properties()) {
    std::string range;
    if (p.has_min() || p.has_max())
      range = fmt::format(" [{}, {}]", p.has_min() ? fmt::format("{:g}", p.min()) : "",
                          p.has_max() ? fmt::format("{:g}", p.max()) : "");
    std::string allowed;
    for (const auto& a : p.allowed_values()) allowed += (allowed.empty() ? " {" : "|") + a;
    if (!allowed.empty()) allowed += "}";
    std::cout << fmt::format("  {:<22} {:<14} {:<4}{}{}{}  {}\n", p.name(),
                             p.error().empty() ? valueText(p.value()) : "(" + p.error() + ")", p.unit(),
                             p.read_only() ? " ro" : "", range, allowed, p.description());
  }
}

void printCaptures(const v1::ListCapturesResponse& r) {
  std::cout << fmt::format("{:<24} {:<11} {:<9} {:<6} {:<12} {:>5} {:>10}  {}\n", "ID", "STATE", "KIND",
                           "MODE", "SUBJECT", "FILES", "SIZE", "PROCESSING");
  for (const auto& c : r.captures())
    std::cout << fmt::format("{:<24} {:<11} {:<9} {:<6} {:<12} {:>5} {:>10}  {}\n", c.id(), c.state(),
                             c.kind(), c.mode(), c.subject_id(), c.files(), humanBytes(c.bytes()),
                             c.processing_state());
}

namespace {

// Each CCD frame's stream statistics from the manifest (absent for frames of older captures and of a
// referenced capture): damaged or lost frames and missing packets point at the link.
void printFrameStreams(const std::string& manifest_json) {
  const nlohmann::json m = nlohmann::json::parse(manifest_json, nullptr, /*allow_exceptions=*/false);
  if (!m.is_object() || !m.contains("bands") || !m["bands"].is_array()) return;
  bool header = false;
  for (const auto& b : m["bands"]) {
    if (!b.is_object()) continue;
    for (const auto& [file_key, stream_key] :
         {std::pair{"file", "stream"}, std::pair{"white", "white_stream"},
          std::pair{"dark", "dark_stream"}}) {
      const auto s = b.find(stream_key);
      const auto f = b.find(file_key);
      if (s == b.end() || !s->is_object() || f == b.end() || !f->is_string()) continue;
      if (!header)
        std::cout << "frames    stream: frames completed / failed / lost, packets missing / resent\n";
      header = true;
      auto n = [&](const char* k) {
        const auto v = s->find(k);
        return v != s->end() && v->is_number_unsigned() ? v->get<uint64_t>() : uint64_t(0);
      };
      std::cout << fmt::format("  {:<42} {} / {} / {}, {} / {}\n", f->get<std::string>(),
                               n("completed_frames"), n("failed_frames"), n("lost_frames"),
                               n("missing_packets"), n("resent_packets"));
    }
  }
}

}  // namespace

void printCapture(const v1::Capture& c) {
  const auto& s = c.summary();
  std::cout << fmt::format("capture   {}\nstate     {}{}\nkind      {} ({} mode)\n", s.id(), s.state(),
                           s.error().empty() ? "" : ": " + s.error(), s.kind(), s.mode());
  if (!s.subject_id().empty() || !s.session_id().empty())
    std::cout << fmt::format("subject   {} session {}\n", s.subject_id(), s.session_id());
  if (!s.notes().empty()) std::cout << "notes     " << s.notes() << "\n";
  std::cout << fmt::format("time      {} → {}\nsteps     {}/{}\n", s.started_at(), s.finished_at(),
                           s.steps_done(), s.steps_total());
  if (!s.references_from().empty()) std::cout << "refs from " << s.references_from() << "\n";
  if (!s.run_id().empty()) std::cout << fmt::format("run       {} (stage {})\n", s.run_id(), s.run_stage());
  if (!s.processing_state().empty())
    std::cout << fmt::format("process   {}{}\n", s.processing_state(),
                             s.processing_error().empty() ? "" : ": " + s.processing_error());
  std::cout << "directory " << c.directory() << "\nfiles\n";
  for (const auto& f : c.files())
    std::cout << fmt::format("  {:<42} {:>10}  {}{}{}\n", f.path(), humanBytes(f.bytes()),
                             f.sha256().substr(0, 16), f.corrupt() ? "  CORRUPT" : "",
                             f.recovered() ? "  (recovered)" : "");
  printFrameStreams(c.manifest_json());
}

Progress::~Progress() { done(); }

void Progress::update(const v1::CaptureEvent& e) {
  using T = v1::CaptureEvent;
  std::string what;
  if (e.type() == T::PROCESSING_STARTED || e.type() == T::PROCESSING_PROGRESS ||
      e.type() == T::PROCESSING_FINISHED)
    what = e.type() == T::PROCESSING_PROGRESS ? "processing " + e.stage() + " " + e.message() : e.message();
  else
    what = e.message();
  const bool processing = e.type() == T::PROCESSING_STARTED || e.type() == T::PROCESSING_PROGRESS ||
                          e.type() == T::PROCESSING_FINISHED;
  if (!tty_) {
    if (processing)
      std::cerr << fmt::format(
          "[processing{}] {}\n",
          e.type() == T::PROCESSING_PROGRESS ? fmt::format(" {:3.0f}%", 100 * e.fraction()) : "",
          e.stage().empty() ? e.message() : e.stage() + (e.message().empty() ? "" : ": " + e.message()));
    else
      std::cerr << fmt::format("[{}/{}] {}\n", std::min(e.step() + 1, e.total_steps()), e.total_steps(),
                               what);
    return;
  }
  if (e.type() == T::OPERATOR_PROMPT || e.type() == T::DEVICE_CHANGED) {
    // Worth a line of its own: the operator must act, or a device went away.
    std::cerr << (drawn_ ? "\n" : "") << "mvhsictl: " << what << "\n";
    drawn_ = false;
    return;
  }
  double fraction = e.fraction();
  const int width = 30;
  const int filled = int(fraction * width + 0.5);
  std::string bar(size_t(std::clamp(filled, 0, width)), '#');
  bar.resize(width, '.');
  if (what.size() > 60) what = what.substr(0, 57) + "...";
  std::cerr << fmt::format("\r[{}] {:3.0f}% {:<60}", bar, 100 * fraction, what) << std::flush;
  drawn_ = true;
}

void Progress::done() {
  if (tty_ && drawn_) std::cerr << "\n";
  drawn_ = false;
}

}  // namespace mvhsi::ctl
