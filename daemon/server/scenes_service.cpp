// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/scenes_service.h"

#include "daemon/server/unary.h"

namespace mvhsi::daemon {

grpc::ServerUnaryReactor* ScenesService::ListScenes(grpc::CallbackServerContext* ctx,
                                                    const v1::ListScenesRequest*,
                                                    v1::ListScenesResponse* resp) {
  auto* world = devices_.rig().world();
  if (!world)
    return finishUnary(
        ctx, absl::FailedPreconditionError("this rig is not simulated: scenes exist only on simulated rigs"));
  resp->set_renderer(world->renderer().name());
  for (const auto& sc : world->renderer().availableScenes()) resp->add_scenes(sc);
  resp->set_current(world->renderer().sceneName());
  resp->set_scene_time_s(world->sceneTimeS());
  return finishUnary(ctx, OkStatus());
}

grpc::ServerUnaryReactor* ScenesService::LoadScene(grpc::CallbackServerContext* ctx,
                                                   const v1::LoadSceneRequest* req,
                                                   v1::LoadSceneResponse* resp) {
  const std::map<std::string, std::string> params(req->params().begin(), req->params().end());
  Status st = controller_.loadScene(req->scene(), params);
  if (st.ok()) resp->set_scene(req->scene());
  return finishUnary(ctx, st);
}

}  // namespace mvhsi::daemon
