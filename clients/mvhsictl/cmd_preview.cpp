// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "session.h"

namespace mvhsi::ctl {

namespace {

struct PreviewOptions {
  std::string out_file, source = "dslr";
  int max_side = 0;
};

void savePreview(const Session& s, const PreviewOptions& o) {
  v1::PreviewRequest req;
  req.set_source(o.source == "ccd" ? v1::PREVIEW_SOURCE_CCD : v1::PREVIEW_SOURCE_DSLR);
  req.set_max_frames(1);
  req.set_max_side(o.max_side);
  req.set_format(std::filesystem::path(o.out_file).extension() == ".png" ? "png" : "jpeg");
  Client c = s.connect();
  auto ctx = c.context(true);
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(int64_t(s.globals.timeout_s * 1000)));
  auto reader = c.preview->StreamPreview(ctx.get(), req);
  v1::PreviewFrame f;
  const bool got = reader->Read(&f);
  ctx->TryCancel();
  const grpc::Status st = reader->Finish();
  if (!got)
    exitWith(reportError(st.ok() ? grpc::Status(grpc::UNKNOWN, "no preview frame arrived") : st,
                         s.globals.server));
  std::ofstream(o.out_file, std::ios::binary) << f.image();
  f.clear_image();
  print(s, f, [&](const v1::PreviewFrame& m) {
    std::cout << fmt::format("{}: {}x{} {} frame from the {}{}\n", o.out_file, m.width(), m.height(),
                             m.format(), m.source(),
                             m.capture_id().empty() ? "" : " (capture " + m.capture_id() + ")");
  });
}

}  // namespace

// `mvhsictl preview --out FILE [--source dslr|ccd] [--max-side N]`: one live-preview frame.
void register_preview(CLI::App& app, Session& s) {
  auto* cmd = app.add_subcommand("preview", "Save one live-preview frame");
  auto o = std::make_shared<PreviewOptions>();
  cmd->add_option("--out", o->out_file, "Image file to write (.jpg or .png)")->required();
  cmd->add_option("--source", o->source, "dslr | ccd")
      ->check(CLI::IsMember({"dslr", "ccd"}))
      ->capture_default_str();
  cmd->add_option("--max-side", o->max_side, "Longest side in pixels");
  cmd->callback([&s, o] { savePreview(s, *o); });
}

}  // namespace mvhsi::ctl
