// SPDX-License-Identifier: Apache-2.0
#include "follow_events.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <thread>

namespace mvhsi::ctl {

namespace {

// Set by the SIGINT handler, polled by the abort thread: a signal handler may do nothing more.
std::atomic<bool> g_interrupted{false};
void onSigint(int) { g_interrupted.store(true); }

void requestAbort(Client& client) {
  v1::AbortCaptureRequest req;
  req.set_reason("Ctrl-C in mvhsictl");
  v1::AbortCaptureResponse resp;
  auto ctx = client.context();
  const grpc::Status st = client.captures->AbortCapture(ctx.get(), req, &resp);
  std::cerr << (st.ok() ? "\nmvhsictl: aborting capture " + resp.capture_id() + "\n"
                        : "\nmvhsictl: abort failed: " + st.error_message() + "\n");
}

}  // namespace

int followEvents(const Session& s, Client& client, grpc::ClientReaderInterface<v1::CaptureEvent>& reader,
                 bool abort_on_ctrl_c) {
  const bool json = s.globals.json;
  Progress progress(!json && ::isatty(2));
  v1::CaptureEvent e, last;
  std::string id;
  std::atomic<bool> finished{false};
  std::jthread watcher;
  if (abort_on_ctrl_c) {
    ::signal(SIGINT, onSigint);
    watcher = std::jthread([&](std::stop_token st) {
      while (!st.stop_requested() && !finished.load()) {
        if (g_interrupted.exchange(false)) requestAbort(client);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
  }
  while (reader.Read(&e)) {
    if (id.empty()) id = e.capture_id();
    if (json)
      std::cout << toJson(e) << "\n" << std::flush;
    else
      progress.update(e);
    last = e;
  }
  finished.store(true);
  const grpc::Status st = reader.Finish();
  progress.done();
  if (!json && !id.empty()) {
    std::cout << id << "\n";
    if (last.type() == v1::CaptureEvent::CAPTURE_FINISHED ||
        last.type() == v1::CaptureEvent::PROCESSING_FINISHED)
      std::cerr << (last.state() == "complete" ? "" : "mvhsictl: " + last.message() + "\n");
  }
  if (!st.ok()) {
    if (id.empty()) return reportError(st, s.globals.server);
    if (json) std::cerr << "mvhsictl: " << codeName(st.error_code()) << ": " << st.error_message() << "\n";
    return kExitIncomplete;
  }
  return kExitOk;
}

}  // namespace mvhsi::ctl
