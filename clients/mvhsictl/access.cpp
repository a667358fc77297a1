// SPDX-License-Identifier: Apache-2.0
#include "access.h"

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace mvhsi::ctl {

namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

// The file's text, or "" with `error` set (naming the option).
std::string readFile(const std::string& path, const std::string& option, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = option + " " + path + ": cannot read it (does it exist? may mvhsictl read it?)";
    return "";
  }
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool isPem(const std::string& text, const std::string& what) {
  return text.find("-----BEGIN " + what) != std::string::npos;
}

}  // namespace

AccessOptions accessFromEnvironment() {
  return {env("MVHSI_TLS_CA"), env("MVHSI_TLS_CERT"), env("MVHSI_TLS_KEY"), env("MVHSI_TOKEN_FILE")};
}

Access loadAccess(const AccessOptions& o) {
  Access a;
  if (!o.tls_cert.empty() && o.tls_key.empty()) {
    a.error = "--tls-cert needs --tls-key (MVHSI_TLS_KEY): the client certificate's private key";
    return a;
  }
  if (o.tls_cert.empty() && !o.tls_key.empty()) {
    a.error = "--tls-key needs --tls-cert (MVHSI_TLS_CERT): the client certificate it belongs to";
    return a;
  }
  if (!o.tls_cert.empty() && o.tls_ca.empty()) {
    a.error = "--tls-cert needs --tls-ca (MVHSI_TLS_CA): the CA certificate that signed mvhsid's certificate";
    return a;
  }
  if (!o.token_file.empty()) {
    const std::string text = readFile(o.token_file, "--token-file", a.error);
    if (!a.error.empty()) return a;
    // The token is the file's first word (the last line `mvhsid token add` printed).
    std::istringstream words(text);
    words >> a.token;
    if (a.token.empty()) {
      a.error = "--token-file " + o.token_file + " is empty: put the token `mvhsid token add` printed in it";
      return a;
    }
  }
  if (o.tls_ca.empty()) {
    a.credentials = grpc::InsecureChannelCredentials();
    return a;
  }
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = readFile(o.tls_ca, "--tls-ca", a.error);
  if (a.error.empty() && !isPem(ssl.pem_root_certs, "CERTIFICATE"))
    a.error = "--tls-ca " + o.tls_ca + " holds no PEM certificate (-----BEGIN CERTIFICATE-----)";
  if (a.error.empty() && !o.tls_cert.empty()) {
    ssl.pem_cert_chain = readFile(o.tls_cert, "--tls-cert", a.error);
    if (a.error.empty() && !isPem(ssl.pem_cert_chain, "CERTIFICATE"))
      a.error = "--tls-cert " + o.tls_cert + " holds no PEM certificate (-----BEGIN CERTIFICATE-----)";
  }
  if (a.error.empty() && !o.tls_key.empty()) {
    ssl.pem_private_key = readFile(o.tls_key, "--tls-key", a.error);
    if (a.error.empty() && !isPem(ssl.pem_private_key, ""))
      a.error = "--tls-key " + o.tls_key + " holds no PEM private key";
  }
  if (!a.error.empty()) return a;
  a.credentials = grpc::SslCredentials(ssl);
  return a;
}

}  // namespace mvhsi::ctl
