// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/server_security.h"

#include <openssl/bio.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include "core/base/atomic_file.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

namespace {

template <typename T, void (*Free)(T*)>
struct OsslDeleter {
  void operator()(T* p) const { Free(p); }
};
using BioPtr = std::unique_ptr<BIO, OsslDeleter<BIO, BIO_free_all>>;
using X509Ptr = std::unique_ptr<X509, OsslDeleter<X509, X509_free>>;
using KeyPtr = std::unique_ptr<EVP_PKEY, OsslDeleter<EVP_PKEY, EVP_PKEY_free>>;

BioPtr memBio(const std::string& pem) { return BioPtr(BIO_new_mem_buf(pem.data(), int(pem.size()))); }

StatusOr<std::string> readPem(const fs::path& path, std::string_view what, std::string_view option) {
  auto text = readFile(path);
  if (!text.ok()) return annotate(text.status(), fmt::format("{} (--{})", what, option));
  return *text;
}

StatusOr<X509Ptr> firstCertificate(const std::string& pem, const fs::path& path, std::string_view what) {
  auto bio = memBio(pem);
  X509Ptr cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert)
    return absl::InvalidArgumentError(
        fmt::format("{} {} holds no PEM certificate (-----BEGIN CERTIFICATE-----)", what, path.string()));
  return cert;
}

}  // namespace

bool isLoopbackListen(std::string_view listen) {
  if (listen.substr(0, 5) == "unix:") return true;
  const size_t colon = listen.rfind(':');
  std::string_view host = colon == std::string_view::npos ? listen : listen.substr(0, colon);
  if (host.substr(0, 5) == "ipv4:" || host.substr(0, 5) == "ipv6:") host.remove_prefix(5);
  if (host == "localhost" || host == "[::1]" || host == "::1") return true;
  return host.substr(0, 4) == "127." && host.find_first_not_of("0123456789.") == std::string_view::npos;
}

Status checkListenSecurity(const std::string& listen, const ServerConfig& c) {
  const bool cert = !c.tls_cert.empty(), key = !c.tls_key.empty();
  if (cert != key)
    return absl::InvalidArgumentError(
        cert ? "--tls-cert needs --tls-key (the server certificate's private key; server.tls_key)"
             : "--tls-key needs --tls-cert (the server certificate; server.tls_cert)");
  if (!c.tls_client_ca.empty() && !cert)
    return absl::InvalidArgumentError(
        "--tls-client-ca verifies client certificates, which needs TLS: add --tls-cert and --tls-key");
  if (isLoopbackListen(listen)) return OkStatus();
  if (!cert)
    return absl::FailedPreconditionError(fmt::format(
        "--listen {} is not a loopback address: serving beyond this host needs TLS (--tls-cert FILE "
        "--tls-key FILE, or server.tls_cert/tls_key; docs/security.md shows how to make them)",
        listen));
  if (c.tokens.empty() && c.tls_client_ca.empty())
    return absl::FailedPreconditionError(fmt::format(
        "--listen {} is not a loopback address: clients must authenticate there (--tokens FILE and/or "
        "--tls-client-ca FILE), else anyone who reaches the port controls the rig",
        listen));
  return OkStatus();
}

StatusOr<ServerSecurity> loadServerSecurity(const std::string& listen, const ServerConfig& c) {
  MVHSI_RETURN_IF_ERROR(checkListenSecurity(listen, c));
  ServerSecurity out;
  if (!c.tokens.empty()) {
    auto tokens = TokenStore::open(c.tokens);
    if (!tokens.ok()) return annotate(tokens.status(), "--tokens");
    out.tokens = std::move(*tokens);
  }
  if (c.tls_cert.empty()) {
    if (!out.tokens) {
      out.credentials = grpc::InsecureServerCredentials();
    } else {
      out.credentials =
          grpc::experimental::LocalServerCredentials(listen.substr(0, 5) == "unix:" ? UDS : LOCAL_TCP);
    }
    return out;
  }
  MVHSI_RETURN_IF_ERROR(checkPrivateFile(c.tls_key, "TLS private key"));
  MVHSI_ASSIGN_OR_RETURN(const std::string cert_pem, readPem(c.tls_cert, "TLS certificate", "tls-cert"));
  MVHSI_ASSIGN_OR_RETURN(const std::string key_pem, readPem(c.tls_key, "TLS private key", "tls-key"));
  MVHSI_ASSIGN_OR_RETURN(X509Ptr cert, firstCertificate(cert_pem, c.tls_cert, "TLS certificate"));
  auto key_bio = memBio(key_pem);
  KeyPtr key(PEM_read_bio_PrivateKey(key_bio.get(), nullptr, nullptr, nullptr));
  if (!key)
    return absl::InvalidArgumentError(fmt::format(
        "TLS private key {} holds no unencrypted PEM private key (mvhsid cannot ask for a passphrase)",
        c.tls_key.string()));
  if (X509_check_private_key(cert.get(), key.get()) != 1)
    return absl::InvalidArgumentError(fmt::format("TLS private key {} does not belong to the certificate {}",
                                                  c.tls_key.string(), c.tls_cert.string()));
  grpc::SslServerCredentialsOptions opts(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  opts.pem_key_cert_pairs.push_back({key_pem, cert_pem});
  if (!c.tls_client_ca.empty()) {
    MVHSI_ASSIGN_OR_RETURN(const std::string ca_pem,
                           readPem(c.tls_client_ca, "client CA certificate", "tls-client-ca"));
    MVHSI_RETURN_IF_ERROR(firstCertificate(ca_pem, c.tls_client_ca, "client CA file").status());
    opts.pem_root_certs = ca_pem;
    opts.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    out.client_certificates = true;
  }
  out.credentials = grpc::SslServerCredentials(opts);
  out.tls = true;
  return out;
}

std::string ServerSecurity::describe() const {
  std::vector<std::string> parts;
  parts.push_back(tls ? "TLS" : (tokens ? "plaintext, loopback peers only" : "plaintext, no authentication"));
  if (client_certificates) parts.push_back("client certificates required");
  if (tokens)
    parts.push_back(fmt::format("bearer tokens ({} in {})", tokens->size(), tokens->path().string()));
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : ", ") + p;
  return out;
}

}  // namespace mvhsi::daemon
