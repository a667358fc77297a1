// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/run_conversions.h"

namespace mvhsi::daemon {

using protocol::RunState;

pb::RunState toProto(RunState state) {
  switch (state) {
    case RunState::Running:
      return pb::RUN_STATE_RUNNING;
    case RunState::Paused:
      return pb::RUN_STATE_PAUSED;
    case RunState::Suspended:
      return pb::RUN_STATE_SUSPENDED;
    case RunState::Finishing:
      return pb::RUN_STATE_FINISHING;
    case RunState::Stopped:
      return pb::RUN_STATE_STOPPED;
    case RunState::Aborted:
      return pb::RUN_STATE_ABORTED;
    case RunState::Failed:
      return pb::RUN_STATE_FAILED;
  }
  return pb::RUN_STATE_UNSPECIFIED;
}

void toProto(const protocol::Protocol& p, pb::ProtocolInfo* out, bool with_content) {
  out->set_name(p.name);
  out->set_title(p.title);
  out->set_description(p.description);
  out->set_sha256(p.sha256);
  for (const auto& s : p.stages) out->add_stages(s.name);
  out->set_planned_captures(p.plannedCaptures());
  out->set_planned_duration_s(p.plannedDurationS());
  if (with_content) out->set_content(p.source);
}

void toProto(const protocol::RunSummary& s, pb::RunInfo* out) {
  out->set_run_id(s.id);
  out->set_protocol(s.protocol);
  out->set_protocol_sha256(s.protocol_sha256);
  out->set_subject_id(s.subject_id);
  out->set_session_id(s.session_id);
  out->set_operator_(s.operator_name);
  out->set_exit_status(s.exit_status);
  out->set_reason(s.reason);
  out->set_state(s.exit_status == "success" ? pb::RUN_STATE_STOPPED
                 : s.exit_status == "abort" ? pb::RUN_STATE_ABORTED
                 : s.exit_status == "fail"  ? pb::RUN_STATE_FAILED
                                            : pb::RUN_STATE_RUNNING);
  out->set_captures(s.captures);
  out->set_stages(s.stages_total);
  out->set_started_at(s.started_at);
  out->set_stopped_at(s.stopped_at);
  out->set_documents(s.documents);
}

void toProto(const protocol::RunStatus& s, pb::RunInfo* out) {
  out->set_active(s.exit_status.empty());
  out->set_state(toProto(s.state));
  out->set_exit_status(s.exit_status);
  out->set_reason(s.reason);
  out->set_pause_requested(s.pause_requested);
  out->set_stage(s.stage);
  out->set_stage_index(s.stage_index);
  out->set_stages(s.stages);
  out->set_stage_elapsed_s(s.stage_elapsed_s);
  out->set_stage_remaining_s(s.stage_remaining_s);
  out->set_captures(s.captures);
  out->set_captures_planned(s.captures_planned);
  if (s.prompt) {
    out->mutable_prompt()->set_seq(s.prompt->seq);
    out->mutable_prompt()->set_stage(s.prompt->stage);
    out->mutable_prompt()->set_text(s.prompt->text);
  }
  out->set_suspension(s.suspension);
  for (const auto& r : s.last_rois) {
    auto* v = out->add_last_sto2();
    v->set_name(r.name);
    v->set_sto2(r.sto2);
    v->set_thb_um_cm(r.thb_uM_cm);
  }
  out->set_last_capture_id(s.last_capture_id);
  out->set_processing_pending(s.processing_pending);
  out->set_time_s(s.time_s);
}

pb::RunDocument toProto(const protocol::Document& d) {
  pb::RunDocument out;
  out.set_name(d.name);
  out.set_seq(d.seq);
  out.set_run_id(d.run_id);
  out.set_time(d.time);
  out.set_time_s(d.time_s);
  out.set_json(d.toJson().dump());
  return out;
}

}  // namespace mvhsi::daemon
