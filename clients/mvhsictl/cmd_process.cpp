// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include "follow_events.h"

namespace mvhsi::ctl {

namespace {

// `mvhsictl process --cancel ID [--reason TEXT]`: answers once the processing has ended.
void cancelProcessing(Session& s, const v1::CancelProcessingRequest& req) {
  auto resp = call<v1::CancelProcessingResponse>(
      s, [&](Client& c, auto* ctx, auto* r) { return c.captures->CancelProcessing(ctx, req, r); });
  print(s, resp, [](const v1::CancelProcessingResponse& m) {
    const bool cancelled = m.state() == v1::PROCESSING_STATE_CANCELLED;
    const bool was_queued = m.previous_state() == v1::PROCESSING_STATE_QUEUED;
    if (cancelled)
      std::cout << fmt::format("cancelled the {} processing of {}\n", was_queued ? "queued" : "running",
                               m.capture_id());
    else  // it ended before the stop reached it
      std::cout << fmt::format("processing of {} ended first: {}{}\n", m.capture_id(),
                               v1::ProcessingState_Name(m.state()),
                               m.error().empty() ? "" : ": " + m.error());
  });
}

}  // namespace

// `mvhsictl process ID`, `mvhsictl process --cancel ID [--reason TEXT]`
void register_process(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("process", "(Re)run post-capture processing of a capture, or cancel it");
  auto req = std::make_shared<v1::ProcessCaptureRequest>();
  auto cancel = std::make_shared<v1::CancelProcessingRequest>();
  auto cancelling = std::make_shared<bool>(false);
  cmd->add_option_function<std::string>("id",
                                        [req, cancel](const std::string& v) {
                                          req->set_id(v);
                                          cancel->set_id(v);
                                        })
      ->required();
  auto* flag = cmd->add_flag("--cancel", *cancelling,
                             "Cancel the capture's queued or running processing instead (it ends cancelled)");
  cmd->add_option_function<std::string>(
         "--reason", [cancel](const std::string& v) { cancel->set_reason(v); }, "Why, with --cancel")
      ->needs(flag);
  cmd->callback([&s, req, cancel, cancelling] {
    if (*cancelling) return cancelProcessing(s, *cancel);
    Client c = s.connect();
    auto ctx = c.context(true);
    auto reader = c.captures->ProcessCapture(ctx.get(), *req);
    if (int code = followEvents(s, c, *reader, false)) exitWith(code);
  });
}

}  // namespace mvhsi::ctl
