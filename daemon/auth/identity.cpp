// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/identity.h"

#include <grpc/grpc_security_constants.h>

#include <vector>

namespace mvhsi::daemon {

std::string certificateSubject(const grpc::AuthContext& auth) {
  const auto values = auth.FindPropertyValues(GRPC_X509_SUBJECT_PROPERTY_NAME);
  return values.empty() ? std::string() : std::string(values.front().data(), values.front().size());
}

namespace {

// RFC 2253 attributes, split at unescaped commas.
std::vector<std::string> subjectParts(std::string_view subject) {
  std::vector<std::string> parts(1);
  for (size_t i = 0; i < subject.size(); ++i) {
    if (subject[i] == '\\' && i + 1 < subject.size()) {
      parts.back() += subject[++i];
    } else if (subject[i] == ',') {
      parts.emplace_back();
    } else {
      parts.back() += subject[i];
    }
  }
  return parts;
}

constexpr std::string_view kBearer = "Bearer ";

}  // namespace

std::optional<Role> roleFromSubject(std::string_view subject) {
  std::optional<Role> lowest;
  for (const auto& part : subjectParts(subject)) {
    if (part.rfind("OU=", 0) != 0) continue;
    auto role = parseRole(std::string_view(part).substr(3));
    if (role.ok() && (!lowest || !grants(*role, *lowest))) lowest = *role;
  }
  return lowest;
}

StatusOr<Identity> Identifier::identify(const grpc::AuthContext& auth,
                                        std::optional<std::string_view> authorization) const {
  Identity id;
  id.certificate = certificateSubject(auth);
  if (tokens_) {
    if (!authorization)
      return absl::UnauthenticatedError(
          "this mvhsid needs a token: send the metadata 'authorization: Bearer <token>' (mvhsictl "
          "--token-file FILE or MVHSI_TOKEN_FILE; an admin makes tokens with `mvhsid token add`)");
    if (authorization->substr(0, kBearer.size()) != kBearer)
      return absl::UnauthenticatedError("the authorization metadata must be 'Bearer <token>'");
    auto entry = tokens_->lookup(authorization->substr(kBearer.size()));
    if (!entry.ok())
      return absl::UnauthenticatedError(
          fmt::format("mvhsid cannot check tokens right now ({}); ask its admin", messageOf(entry.status())));
    if (!*entry)
      return absl::UnauthenticatedError(
          "the token is not known to this mvhsid (revoked, mistyped, or made for another daemon)");
    id.principal = (*entry)->name;
    id.role = (*entry)->role;
    return id;
  }
  if (client_certificates_) {
    if (id.certificate.empty())
      return absl::UnauthenticatedError(
          "this mvhsid needs a client certificate (mvhsictl --tls-cert/--tls-key)");
    id.principal = id.certificate;
    id.role = roleFromSubject(id.certificate);
    if (!id.role)
      return absl::PermissionDeniedError(fmt::format(
          "the client certificate '{}' names no role: without tokens the certificate's OU must be viewer, "
          "operator or admin (docs/security.md)",
          id.certificate));
  }
  return id;
}

Identity Identifier::of(const grpc::ServerContextBase& ctx) const {
  std::optional<std::string_view> authorization;
  const auto& md = ctx.client_metadata();
  if (auto it = md.find("authorization"); it != md.end())
    authorization = std::string_view(it->second.data(), it->second.size());
  auto auth = ctx.auth_context();
  if (!auth) return {};
  auto id = identify(*auth, authorization);
  if (id.ok()) return *id;
  Identity anonymous;
  anonymous.certificate = certificateSubject(*auth);
  return anonymous;
}

std::string peerHost(std::string_view peer) {
  for (std::string_view scheme : {"ipv4:", "ipv6:"}) {
    if (peer.substr(0, scheme.size()) != scheme) continue;
    std::string_view rest = peer.substr(scheme.size());
    const size_t colon = rest.rfind(':');
    return std::string(colon == std::string_view::npos ? rest : rest.substr(0, colon));
  }
  return std::string(peer);
}

}  // namespace mvhsi::daemon
