#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Remote access as a lab would set it up (docs/security.md): certificates made at test time by the openssl
commands docs/security.md gives, tokens from `mvhsid token add`, mvhsid on a non-loopback address with TLS,
client certificates and tokens; then Debian's python3-grpcio and mvhsictl connect with the same files, and
`mvhsi audit verify` checks the audit trail and finds an edited line.

usage: python_tls_client_test.py --mvhsid PATH --mvhsictl PATH --mvhsi PATH --source-dir DIR --config FILE
                                 --workdir DIR
"""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import unittest

ARGS = None
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def lab_ca_commands(security_md):
    """The openssl block of docs/security.md's lab CA section, for a server called localhost/127.0.0.1."""
    text = slurp(security_md)
    section = text[text.index("## A lab CA with openssl"):]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return block.replace("rig.lab", "localhost").replace("10.1.2.3", "127.0.0.1")


def slurp(path, mode="r"):
    with open(path, mode) as f:
        return f.read()


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, **kw)


class TlsClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        import grpc  # noqa: F401  (python3-grpcio)
        import python_client_test
        python_client_test.ARGS = ARGS
        cls.pb = python_client_test.stubs()
        cls.tls = os.path.join(ARGS.workdir, "tls")
        shutil.rmtree(cls.tls, ignore_errors=True)
        os.makedirs(cls.tls)
        done = run(["/bin/sh", "-e", "-c", lab_ca_commands(os.path.join(ARGS.source_dir, "docs", "security.md"))],
                   cwd=cls.tls)
        if done.returncode != 0:
            raise RuntimeError("the documented openssl commands failed:\n" + done.stderr)
        cls.tokens = os.path.join(ARGS.workdir, "tokens")
        if os.path.exists(cls.tokens):
            os.remove(cls.tokens)
        cls.token = {}
        for role in ["viewer", "operator"]:
            added = run([ARGS.mvhsid, "token", "add", role + "-1", "--role", role, "--tokens", cls.tokens])
            assert added.returncode == 0, added.stderr
            cls.token[role] = added.stdout.strip().splitlines()[-1]
            with open(os.path.join(ARGS.workdir, role + ".token"), "w") as f:
                f.write(cls.token[role] + "\n")
        cls.audit = os.path.join(ARGS.workdir, "data", "audit.log")
        if os.path.exists(cls.audit):
            os.remove(cls.audit)
        port_file = os.path.join(ARGS.workdir, "port")
        if os.path.exists(port_file):
            os.remove(port_file)
        cls.log = open(os.path.join(ARGS.workdir, "mvhsid.log"), "w")
        cls.daemon = subprocess.Popen(
            [ARGS.mvhsid, "--config", ARGS.config, "--listen", "0.0.0.0:0", "--data",
             os.path.join(ARGS.workdir, "data"), "--port-file", port_file, "--no-processing", "--zero-latency",
             "--tls-cert", cls.file("server.crt"), "--tls-key", cls.file("server.key"),
             "--tls-client-ca", cls.file("ca.crt"), "--tokens", cls.tokens],
            stdout=cls.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 20
        while not os.path.exists(port_file):
            if cls.daemon.poll() is not None or time.time() > deadline:
                raise RuntimeError("mvhsid did not start; see " + cls.log.name)
            time.sleep(0.05)
        cls.port = int(slurp(port_file))
        cls.server = f"127.0.0.1:{cls.port}"

    @classmethod
    def tearDownClass(cls):
        cls.daemon.send_signal(signal.SIGTERM)
        code = cls.daemon.wait(timeout=15)
        cls.log.close()
        assert code == 0, f"mvhsid exited with {code} on SIGTERM"

    @classmethod
    def file(cls, name):
        return os.path.join(cls.tls, name)

    def channel(self, client_cert=True):
        import grpc
        read = lambda n: slurp(self.file(n), "rb")
        creds = grpc.ssl_channel_credentials(root_certificates=read("ca.crt"),
                                             private_key=read("tech-07.key") if client_cert else None,
                                             certificate_chain=read("tech-07.crt") if client_cert else None)
        return grpc.secure_channel(self.server, creds)

    def bearer(self, role):
        return [("authorization", "Bearer " + self.token[role])]

    def test_non_loopback_without_tls_is_refused_at_start(self):
        done = run([ARGS.mvhsid, "--config", ARGS.config, "--listen", "0.0.0.0:0", "--data",
                    os.path.join(ARGS.workdir, "data-refused"), "--no-processing"])
        self.assertEqual(done.returncode, 1)
        self.assertIn("is not a loopback address: serving beyond this host needs TLS", done.stderr)

    def test_token_is_printed_once_and_stored_hashed(self):
        self.assertRegex(self.token["viewer"], r"^mvhsi_[A-Za-z0-9_-]{43}$")
        self.assertNotIn(self.token["viewer"], slurp(self.tokens))
        self.assertEqual(os.stat(self.tokens).st_mode & 0o777, 0o600)
        listed = run([ARGS.mvhsid, "token", "list", "--tokens", self.tokens])
        self.assertEqual(listed.returncode, 0)
        self.assertIn("operator-1", listed.stdout)
        self.assertNotIn(self.token["operator"], listed.stdout)

    def test_python_client_with_tls_client_certificate_and_token(self):
        import grpc
        pb = self.pb
        with self.channel() as ch:
            health = pb["health_pb2_grpc"].HealthStub(ch)
            r = health.Check(pb["health_pb2"].HealthCheckRequest(), timeout=10)  # open: no token
            self.assertEqual(r.status, pb["health_pb2"].HealthCheckResponse.SERVING)
            d = pb["daemon_pb2_grpc"].DaemonStub(ch)
            with self.assertRaises(grpc.RpcError) as e:
                d.GetStatus(pb["daemon_pb2"].GetStatusRequest(), timeout=10)
            self.assertEqual(e.exception.code(), grpc.StatusCode.UNAUTHENTICATED)
            self.assertIn("authorization: Bearer <token>", e.exception.details())
            s = d.GetStatus(pb["daemon_pb2"].GetStatusRequest(), timeout=10, metadata=self.bearer("viewer"))
            self.assertEqual(s.rig_name, "python-test-rig")

            cap = pb["captures_pb2_grpc"].CapturesStub(ch)
            req = pb["captures_pb2"].StartCaptureRequest(wavelengths_nm=[540], subject_id="S-0042",
                                                          skip_processing=True)
            with self.assertRaises(grpc.RpcError) as e:
                list(cap.StartCapture(req, timeout=30, metadata=self.bearer("viewer")))
            self.assertEqual(e.exception.code(), grpc.StatusCode.PERMISSION_DENIED)
            self.assertIn("needs operator", e.exception.details())
            events = list(cap.StartCapture(req, timeout=60, metadata=self.bearer("operator")))
            self.assertEqual(events[-1].state, "complete")

            dev = pb["devices_pb2_grpc"].DevicesStub(ch)
            with self.assertRaises(grpc.RpcError) as e:
                dev.SetProperty(pb["devices_pb2"].SetPropertyRequest(role="lctf", name="settle_ms", text="70"),
                                timeout=10, metadata=self.bearer("operator"))
            self.assertEqual(e.exception.code(), grpc.StatusCode.PERMISSION_DENIED)

    def test_certificate_alone_its_ou_is_the_role(self):
        """Mutual TLS without tokens: the client certificate's subject is the principal, its OU the role."""
        import grpc
        pb = self.pb
        port_file = os.path.join(ARGS.workdir, "port-cert-only")
        if os.path.exists(port_file):
            os.remove(port_file)
        with open(os.path.join(ARGS.workdir, "mvhsid-cert-only.log"), "w") as log:
            daemon = subprocess.Popen(
                [ARGS.mvhsid, "--config", ARGS.config, "--listen", "0.0.0.0:0", "--data",
                 os.path.join(ARGS.workdir, "data-cert-only"), "--port-file", port_file, "--no-processing",
                 "--zero-latency", "--tls-cert", self.file("server.crt"), "--tls-key", self.file("server.key"),
                 "--tls-client-ca", self.file("ca.crt")], stdout=log, stderr=subprocess.STDOUT)
            try:
                deadline = time.time() + 20
                while not os.path.exists(port_file):
                    self.assertIsNone(daemon.poll(), "mvhsid did not start")
                    self.assertLess(time.time(), deadline)
                    time.sleep(0.05)
                read = lambda n: slurp(self.file(n), "rb")
                creds = grpc.ssl_channel_credentials(read("ca.crt"), read("tech-07.key"), read("tech-07.crt"))
                with grpc.secure_channel(f"127.0.0.1:{int(slurp(port_file))}", creds) as ch:
                    cap = pb["captures_pb2_grpc"].CapturesStub(ch)
                    req = pb["captures_pb2"].StartCaptureRequest(wavelengths_nm=[560], skip_processing=True)
                    events = list(cap.StartCapture(req, timeout=60))  # OU=operator may capture …
                    self.assertEqual(events[-1].state, "complete")
                    dev = pb["devices_pb2_grpc"].DevicesStub(ch)
                    with self.assertRaises(grpc.RpcError) as e:  # … but not set properties (admin)
                        dev.SetProperty(pb["devices_pb2"].SetPropertyRequest(role="lctf", name="settle_ms",
                                                                             text="70"), timeout=10)
                    self.assertEqual(e.exception.code(), grpc.StatusCode.PERMISSION_DENIED)
                    self.assertIn("'CN=tech-07,OU=operator,O=Lab' has the role operator", e.exception.details())
            finally:
                daemon.send_signal(signal.SIGTERM)
                self.assertEqual(daemon.wait(timeout=15), 0)

    def test_without_a_client_certificate_the_handshake_fails(self):
        import grpc
        pb = self.pb
        with self.channel(client_cert=False) as ch:
            with self.assertRaises(grpc.RpcError) as e:
                pb["daemon_pb2_grpc"].DaemonStub(ch).GetStatus(pb["daemon_pb2"].GetStatusRequest(), timeout=10,
                                                               metadata=self.bearer("viewer"))
            self.assertEqual(e.exception.code(), grpc.StatusCode.UNAVAILABLE)

    def ctl(self, *args, env=None):
        return run([ARGS.mvhsictl, "--server", self.server, *args], env=env)

    def test_mvhsictl_with_the_same_files_and_variables(self):
        files = ["--tls-ca", self.file("ca.crt"), "--tls-cert", self.file("tech-07.crt"),
                 "--tls-key", self.file("tech-07.key")]
        token = ["--token-file", os.path.join(ARGS.workdir, "viewer.token")]
        done = self.ctl(*files, *token, "status", "--json")
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("python-test-rig", done.stdout)
        env = dict(os.environ, MVHSI_TLS_CA=self.file("ca.crt"), MVHSI_TLS_CERT=self.file("tech-07.crt"),
                   MVHSI_TLS_KEY=self.file("tech-07.key"), MVHSI_TOKEN_FILE=token[1])
        done = self.ctl("status", env=env)
        self.assertEqual(done.returncode, 0, done.stderr)

        done = self.ctl(*files, "status")
        self.assertEqual(done.returncode, 1)
        self.assertIn("UNAUTHENTICATED", done.stderr)
        self.assertIn("--token-file", done.stderr)
        done = self.ctl("--tls-ca", self.file("ca.crt"), "--tls-cert", self.file("tech-07.crt"), *token, "status")
        self.assertEqual(done.returncode, 2)
        self.assertIn("--tls-cert needs --tls-key (MVHSI_TLS_KEY)", done.stderr)
        done = self.ctl("--tls-cert", self.file("tech-07.crt"), "--tls-key", self.file("tech-07.key"), "status")
        self.assertEqual(done.returncode, 2)
        self.assertIn("--tls-cert needs --tls-ca (MVHSI_TLS_CA)", done.stderr)
        done = self.ctl(*files, "--token-file", os.path.join(ARGS.workdir, "missing.token"), "status")
        self.assertEqual(done.returncode, 2)
        self.assertIn("--token-file", done.stderr)
        done = self.ctl(*token, "status")  # plaintext against TLS
        self.assertEqual(done.returncode, 1)
        self.assertIn("--tls-ca", done.stderr)

    def test_zz_audit_log_records_and_verifies(self):
        # Runs last (zz): the other tests' calls are in the log by now.
        text = slurp(self.audit)
        self.assertIn('"principal":"operator-1"', text)
        self.assertIn('"subject_id":"S-0042"', text)
        self.assertIn('"outcome":"PERMISSION_DENIED"', text)
        self.assertIn("O=Lab", text)  # the client certificate's subject
        done = run([ARGS.mvhsi, "audit", "verify", self.audit])
        self.assertEqual(done.returncode, 0, done.stdout + done.stderr)
        self.assertIn("intact", done.stdout)
        lines = text.splitlines(keepends=True)
        copy = os.path.join(ARGS.workdir, "audit-edited.log")
        with open(copy, "w") as f:
            f.write("".join(lines[:2] + [lines[2].replace('"seq":3', '"seq":30')] + lines[3:]))
        done = run([ARGS.mvhsi, "audit", "verify", copy])
        self.assertEqual(done.returncode, 1)
        self.assertIn(":3: the hash does not match", done.stdout)
        with open(copy, "w") as f:
            f.write("".join(lines[:1] + lines[2:]))
        done = run([ARGS.mvhsi, "audit", "verify", copy])
        self.assertEqual(done.returncode, 1)
        self.assertIn(":2: the hash does not match", done.stdout)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    for a in ["--mvhsid", "--mvhsictl", "--mvhsi", "--source-dir", "--config", "--workdir"]:
        parser.add_argument(a, required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
