// SPDX-License-Identifier: Apache-2.0
#include <sstream>

#include "follow_events.h"

namespace mvhsi::ctl {

namespace {

struct CaptureOptions {
  std::string wavelengths, exposures, white_exposures, mode, kind = "subject", subject, session, notes,
                                                             references;
  bool white = false, dark = false, raw = false, no_processing = false, wait_processing = false;
};

std::vector<double> parseList(const std::string& text, const char* what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    try {
      size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw CLI::ValidationError(what, "'" + item + "' is not a number");
    }
  }
  return out;
}

v1::StartCaptureRequest request(const CaptureOptions& o) {
  v1::StartCaptureRequest req;
  for (double w : parseList(o.wavelengths, "--wavelengths")) req.add_wavelengths_nm(w);
  for (double e : parseList(o.exposures, "--exposure")) req.add_exposures_s(e);
  for (double e : parseList(o.white_exposures, "--white-exposure")) req.add_white_exposures_s(e);
  if (o.mode == "lctf") req.set_mode(v1::SPECTRAL_MODE_LCTF);
  if (o.mode == "ol490") req.set_mode(v1::SPECTRAL_MODE_OL490);
  req.set_kind(o.kind == "reference" ? v1::CAPTURE_KIND_REFERENCE : v1::CAPTURE_KIND_SUBJECT);
  req.set_subject_id(o.subject);
  req.set_session_id(o.session);
  req.set_notes(o.notes);
  req.set_white(o.white);
  req.set_dark(o.dark);
  req.set_references_from(o.references);
  if (o.raw) req.set_dslr_raw(true);
  req.set_skip_processing(o.no_processing);
  req.set_wait_for_processing(o.wait_processing);
  return req;
}

}  // namespace

// `mvhsictl capture [options]`: progress on stderr, the capture id on stdout; Ctrl-C aborts the capture.
void register_capture(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("capture", "Run a capture (progress on stderr, capture id on stdout)");
  auto o = std::make_shared<CaptureOptions>();
  cmd->add_option("--wavelengths", o->wavelengths,
                  "Comma-separated band centres in nm (default: the daemon's list)");
  cmd->add_option("--mode", o->mode, "lctf | ol490 (default: the daemon's)")
      ->check(CLI::IsMember({"lctf", "ol490"}));
  cmd->add_option("--exposure", o->exposures, "CCD exposure in s: one value or one per wavelength");
  cmd->add_option("--white-exposure", o->white_exposures,
                  "White-reference exposure in s (default: exposure × scale)");
  cmd->add_option("--kind", o->kind, "subject | reference (white + dark only)")
      ->check(CLI::IsMember({"subject", "reference"}))
      ->capture_default_str();
  cmd->add_option("--subject", o->subject, "Subject id");
  cmd->add_option("--session", o->session, "Session id");
  cmd->add_option("--notes", o->notes, "Free text");
  auto* white = cmd->add_flag("--white", o->white, "Take white-reference frames (white tile)");
  auto* dark = cmd->add_flag("--dark", o->dark, "Take dark frames (light off)");
  cmd->add_option("--references", o->references, "Use the white/dark frames of this reference capture")
      ->excludes(white)
      ->excludes(dark);
  cmd->add_flag("--raw", o->raw, "Also store the DSLR raw mosaic");
  cmd->add_flag("--no-processing", o->no_processing, "Do not run post-capture processing");
  cmd->add_flag("--wait", o->wait_processing, "Wait for processing to finish too");
  cmd->callback([&s, o] {
    const v1::StartCaptureRequest req = request(*o);
    Client c = s.connect();
    auto ctx = c.context(true);
    auto reader = c.captures->StartCapture(ctx.get(), req);
    if (int code = followEvents(s, c, *reader, true)) exitWith(code);
  });
}

}  // namespace mvhsi::ctl
