// SPDX-License-Identifier: Apache-2.0
// Writes the grpc_requests fuzz target's seed corpus: one plausible request per RPC, its first byte the RPC's
// index in tests/fuzz/grpc/rpc_table.h. Run after adding an RPC to the table:
//   build/tests/fuzz/grpc_requests_write_seeds tests/fuzz/corpus/grpc_requests
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/fuzz/grpc/rpc_table.h"

namespace {

namespace pb = mvhsi::v1;
const std::string kId(mvhsi::fuzz::kCapturePlaceholder);

std::string seedFor(const std::string& rpc) {
  if (rpc == "Captures.StartCapture") {
    pb::StartCaptureRequest r;
    r.add_wavelengths_nm(520);
    r.add_wavelengths_nm(560);
    r.add_exposures_s(0.05);
    r.set_subject_id("SIM-1");
    r.set_notes("seed");
    r.set_references_from(kId);
    r.set_skip_processing(true);
    return r.SerializeAsString();
  }
  if (rpc == "Captures.DownloadFile") {
    pb::DownloadFileRequest r;
    r.set_capture_id(kId);
    r.set_path("manifest.json");
    r.set_offset(10);
    return r.SerializeAsString();
  }
  if (rpc == "Captures.ListCaptures") {
    pb::ListCapturesRequest r;
    r.set_limit(5);
    r.set_subject_id("SIM-1");
    return r.SerializeAsString();
  }
  if (rpc == "Devices.GetDevice") {
    pb::GetDeviceRequest r;
    r.set_role("ccd");
    return r.SerializeAsString();
  }
  if (rpc == "Devices.SetProperty") {
    pb::SetPropertyRequest r;
    r.set_role("ccd");
    r.set_name("exposure_s");
    r.set_text("0.02");
    return r.SerializeAsString();
  }
  if (rpc == "Preview.StreamPreview") {
    pb::PreviewRequest r;
    r.set_max_frames(2);
    r.set_max_side(64);
    return r.SerializeAsString();
  }
  if (rpc == "Protocols.StartRun" || rpc == "Protocols.ValidateProtocol") {
    const char* yaml =
        "schema: mvhsi.protocol/1\nname: seed\nstages:\n  - name: baseline\n    duration_s: 1\n    "
        "cadence_s: 1\n";
    if (rpc == "Protocols.ValidateProtocol") {
      pb::ValidateProtocolRequest r;
      r.set_content(yaml);
      return r.SerializeAsString();
    }
    pb::StartRunRequest r;
    r.set_content(yaml);
    r.set_subject_id("SIM-1");
    r.set_ack_all(true);
    return r.SerializeAsString();
  }
  if (rpc == "Scenes.LoadScene") {
    pb::LoadSceneRequest r;
    r.set_scene("blood_phantom");
    (*r.mutable_params())["seed"] = "3";
    return r.SerializeAsString();
  }
  if (rpc == "Captures.CancelProcessing") {
    pb::CancelProcessingRequest r;
    r.set_id(kId);
    r.set_reason("seed");
    return r.SerializeAsString();
  }
  if (rpc.rfind("Captures.", 0) == 0) {  // the rest of Captures name one capture in field 1
    pb::GetCaptureRequest r;
    r.set_id(kId);
    return r.SerializeAsString();
  }
  return "";  // an empty request: every field at its default
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  const auto& table = mvhsi::fuzz::rpcTable();
  for (size_t i = 0; i < table.size(); ++i) {
    std::string name = table[i].name;
    const std::string bytes = std::string(1, static_cast<char>(i)) + seedFor(name);
    std::replace(name.begin(), name.end(), '.', '-');
    std::ofstream(dir / (name + ".bin"), std::ios::binary) << bytes;
  }
  std::printf("wrote %zu seeds to %s\n", table.size(), dir.c_str());
  return 0;
}
