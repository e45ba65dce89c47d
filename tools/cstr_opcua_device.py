#!/usr/bin/env python3
"""An OPC UA server that *is* the CSTR of the paper's eq (37), for tests and demos.

An independent implementation (Python asyncua, not the bridge's OPC UA client): a server
on 127.0.0.1:PORT that integrates the reactor on its own clock, one period per step, with
the latest cooling command a client wrote. The OPC UA twin of tools/cstr_device.py.

    python3 tools/cstr_opcua_device.py PORT [--period S] [--substeps N] [--log FILE] [--state FILE]
        [--u-type double|float|int16] [--bad-every N] [--uncertain-every N] [--freeze-timestamps]
        [--security none|sign-encrypt|both] [--cert FILE --key FILE --trusted DIR] [--users FILE]

Endpoint opc.tcp://127.0.0.1:PORT/hil/cstr; namespace urn:hil:cstr is ns=2. Once it
listens it prints one line to stdout, `ready opc.tcp://127.0.0.1:PORT/hil/cstr ns=2`.
Nodes, in object ns=2;s=Reactor (under Objects):
    ns=2;s=Reactor.Temperature     Double, read-only     y = x2, reactor temperature
    ns=2;i=1001                    Double, read-only     the same DataValue as Temperature
    ns=2;s=Reactor.Cooling         writable              u, cooling-jacket command, of the
                                                         --u-type: Double, Float, or Int16
                                                         holding round(u*100) (a client then
                                                         writes with scale 0.01: u = raw/100)
    ns=2;s=Reactor.Heartbeat       UInt16, writable      written by the client every tick
    ns=2;s=Reactor.HeartbeatsSeen  UInt32, read-only     heartbeat changes seen (wrapping)
    ns=2;s=Reactor.ReadOnly        Double, read-only     Ts = 0.3, never changes
A write to a read-only node gets BadNotWritable; a write of another type than the node's
(e.g. a Float to a Double Cooling) gets BadTypeMismatch and leaves u unchanged.

Each step integrates eq (37)'s right-hand side over Ts = 0.3 (model time) with N explicit
Euler sub-steps of Ts/N: N = 1 is eq (37) exactly; a larger N is the continuous reactor
that eq (37) discretises. After each step Temperature is published with a fresh
SourceTimestamp (the wall clock); with --bad-every N every Nth step's value carries
StatusCode BadSensorFailure instead of Good (the value is still the number), with
--uncertain-every N UncertainLastUsableValue (Bad wins when both fall on a step); with
--freeze-timestamps the SourceTimestamp stays at the first published value's (start-up),
so the value looks stale. Every written u is appended to --log as `t_s,u`
(CLOCK_MONOTONIC seconds), flushed per line. With --state FILE the state is saved every
step and a restarted device resumes from it, having integrated the time it was down with
the last command held (the same file format as cstr_device.py). SIGTERM (or SIGINT)
stops it cleanly (state saved, exit 0); SIGKILL loses at most the current step.

Security (--security): `none` offers only the None endpoint; `sign-encrypt` only
Basic256Sha256 SignAndEncrypt; `both` the two (a secure channel asking for anything else
gets an ERR message BadSecurityPolicyRejected and is closed). Anything but none needs
--cert and --key (the server's own certificate, DER or PEM, and PEM key; its
SubjectAltName URI becomes the server's ApplicationUri, else it is urn:hil:cstr:server)
and --trusted DIR (the client certificates, .der or .pem, that it trusts): a client whose
certificate is not byte-for-byte in DIR is refused at CreateSession with
BadCertificateUntrusted (the secure channel itself opens), and the client's ApplicationUri
must be the URI in its certificate (else BadCertificateUriInvalid). tools/opcua_certs.py
makes such a set. Without --users only anonymous sessions are
accepted; with --users FILE (lines `user:password`, `#` comments) only those users may
log in (UserName token), anonymous gets BadIdentityTokenRejected and a wrong password
BadUserAccessDenied.

Needs asyncua 2.1.0 (`python3 -m pip install asyncua==2.1.0`); without it, or with another
release, it says so and exits 2 before it listens.
"""

import argparse
import asyncio
import hmac
import json
import logging
import math
import os
import signal
import sys
import time
from datetime import datetime, timezone

# The asyncua release this device is written against (it reaches into the server's
# address space and attribute service, whose internals change between releases).
ASYNCUA = "2.1.0"

try:
    from importlib.metadata import PackageNotFoundError, version

    try:
        found_version = version("asyncua")
    except PackageNotFoundError:
        found_version = None
    if found_version != ASYNCUA:
        raise ImportError(f"found asyncua {found_version}" if found_version else "asyncua is not installed")
    from asyncua import Server, ua
    from asyncua.crypto.permission_rules import User, UserRole
    from asyncua.crypto.uacrypto import load_certificate
    from asyncua.crypto.validator import CertificateValidator, CertificateValidatorOptions
    from asyncua.common.utils import ServiceError
    from asyncua.server.uaprocessor import UaProcessor
    from asyncua.ua.ua_binary import uatcp_to_binary
    from cryptography import x509
    from cryptography.hazmat.primitives.serialization import Encoding
except ImportError as e:
    print(
        f"cstr_opcua_device.py: needs asyncua {ASYNCUA} ({e}); "
        f"install it with: python3 -m pip install asyncua=={ASYNCUA}",
        file=sys.stderr,
    )
    sys.exit(2)

DA, PHI, B, BETA, TS = 0.072, 20.0, 8.0, 0.3, 0.3  # paper section 5, Ts in model time
NS_URI = "urn:hil:cstr"
APP_URI = "urn:hil:cstr:server"  # without --cert; with one, its SubjectAltName URI
PATH = "/hil/cstr"
ALIAS_ID = 1001
U_TYPES = {"double": ua.VariantType.Double, "float": ua.VariantType.Float, "int16": ua.VariantType.Int16}
INT16_SCALE = 100  # --u-type int16: the register holds round(u * 100)
VALUE = ua.AttributeIds.Value


class Reactor:
    def __init__(self, args):
        self.args = args
        self.x1, self.x2, self.u = 0.0, 0.0, 0.0
        self.heartbeat, self.heartbeats_seen = None, 0
        self.log = open(args.log, "a", buffering=1) if args.log else None
        if args.state and os.path.exists(args.state):
            with open(args.state) as fh:
                s = json.load(fh)
            self.x1, self.x2, self.u = s["x1"], s["x2"], s["u"]
            down = max(0.0, time.time() - s["wall_s"])
            for _ in range(min(int(down / args.period), 100_000)):
                self.step()

    def step(self):
        h = TS / self.args.substeps
        for _ in range(self.args.substeps):
            r = DA * (1.0 - self.x1) * math.exp(self.x2 / (1.0 + self.x2 / PHI))
            self.x1, self.x2 = (
                self.x1 - h * self.x1 + h * r,
                self.x2 - h * self.x2 * (1.0 + BETA) + h * BETA * self.u + h * B * r,
            )

    def save(self):
        if self.args.state:
            tmp = self.args.state + ".tmp"
            with open(tmp, "w") as fh:
                json.dump({"x1": self.x1, "x2": self.x2, "u": self.u, "wall_s": time.time()}, fh)
            os.replace(tmp, self.args.state)

    def written_u(self, u):
        self.u = u
        if self.log:
            self.log.write(f"{time.monotonic():.6f},{self.u!r}\n")

    def written_heartbeat(self, hb):
        """Returns whether it changed (the first write counts, as in cstr_device.py)."""
        changed = hb != self.heartbeat
        if changed:
            self.heartbeats_seen = (self.heartbeats_seen + 1) & 0xFFFFFFFF
        self.heartbeat = hb
        return changed


def u_to_variant(u, vtype):
    if vtype == ua.VariantType.Int16:
        return ua.Variant(max(-32768, min(32767, round(u * INT16_SCALE))), vtype)
    return ua.Variant(float(u), vtype)


def variant_to_u(value, vtype):
    return value / INT16_SCALE if vtype == ua.VariantType.Int16 else float(value)


class Users:
    """asyncua user manager for --users: only the listed user:password pairs get a session."""

    def __init__(self, path):
        self.users = {}
        with open(path) as fh:
            for n, line in enumerate(fh, 1):
                line = line.rstrip("\r\n")
                if not line.strip() or line.lstrip().startswith("#"):
                    continue
                if ":" not in line:
                    sys.exit(f"{path}:{n}: expected user:password")
                user, password = line.split(":", 1)
                self.users[user] = password.encode()

    def get_user(self, iserver, username=None, password=None, certificate=None):
        if username is None or username not in self.users:
            return None
        given = password.encode() if isinstance(password, str) else (password or b"")
        if not hmac.compare_digest(given, self.users[username]):
            return None
        return User(role=UserRole.User, name=username)


class TrustedDir:
    """Certificate validator: asyncua's checks of time range, ApplicationUri, key usage and
    extended key usage (clientAuth), then the certificate itself must be in DIR. (asyncua's
    own TrustStore builds a chain with cryptography's verifier, which wants a CA: a
    self-signed application certificate is trusted by being listed, as OPC UA does it.)"""

    def __init__(self, trusted_dir):
        self.dir = trusted_dir
        self.checks = CertificateValidator(
            CertificateValidatorOptions.EXT_VALIDATION | CertificateValidatorOptions.PEER_CLIENT
        )
        self.trusted = set()

    async def load(self):
        for name in sorted(os.listdir(self.dir)):
            if name.lower().endswith((".der", ".pem", ".crt")):
                cert = await load_certificate(os.path.join(self.dir, name))
                self.trusted.add(cert.public_bytes(Encoding.DER))
        return len(self.trusted)

    async def __call__(self, cert, app_description):
        if cert.public_bytes(Encoding.DER) not in self.trusted:
            print(
                f"cstr_opcua_device: refused untrusted client certificate {cert.subject.rfc4514_string()}"
                f" ({app_description.ApplicationUri})",
                file=sys.stderr,
                flush=True,
            )
            raise ServiceError(ua.StatusCodes.BadCertificateUntrusted)
        await self.checks.validate(cert, app_description)


def reject_unoffered_policies():
    """A client that opens a secure channel with a policy/mode the device does not offer
    (e.g. SignAndEncrypt against --security none) makes asyncua log "No matching policy" and
    leave the connection open and unanswered, so the client only times out. Answer it as
    OPC UA Part 6 does instead: an ERR message BadSecurityPolicyRejected, then close."""
    inner = UaProcessor.process

    async def process(self, header, body):
        try:
            return await inner(self, header, body)
        except ua.UaError as e:
            if not str(e).startswith("No matching policy"):
                raise
            print(f"cstr_opcua_device: refused secure channel: {e}", file=sys.stderr, flush=True)
            err = ua.ErrorMessage(ua.StatusCode(ua.StatusCodes.BadSecurityPolicyRejected), str(e))
            self._transport.write(uatcp_to_binary(ua.MessageType.Error, err))
            return False  # asyncua closes the connection

    UaProcessor.process = process


class Device:
    def __init__(self, args, reactor):
        self.args = args
        self.reactor = reactor
        self.u_type = U_TYPES[args.u_type]
        self.server = Server()
        self.idx = None
        self.first_source_ts = None
        self.tasks = set()

    async def setup(self):
        args = self.args
        server = self.server
        await server.init()
        url = f"opc.tcp://127.0.0.1:{args.port}{PATH}"
        self.url = url
        server.set_endpoint(url)
        server.set_server_name("hil CSTR OPC UA device")
        server.product_uri = "urn:hil:cstr:device"

        policies = {
            "none": [ua.SecurityPolicyType.NoSecurity],
            "sign-encrypt": [ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt],
            "both": [ua.SecurityPolicyType.NoSecurity, ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt],
        }[args.security]
        server.set_security_policy(policies)
        if args.cert:
            await server.load_certificate(args.cert)
            await server.load_private_key(args.key)
            cert = server.iserver.certificate
            try:
                san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName)
                uris = san.value.get_values_for_type(x509.UniformResourceIdentifier)
            except x509.ExtensionNotFound:
                uris = []
            await server.set_application_uri(uris[0] if uris else APP_URI)
        else:
            await server.set_application_uri(APP_URI)
        if args.trusted:
            validator = TrustedDir(args.trusted)
            n = await validator.load()
            print(f"cstr_opcua_device: {n} trusted client certificate(s) in {args.trusted}", file=sys.stderr)
            server.set_certificate_validator(validator)
        if args.users:
            server.iserver.set_user_manager(Users(args.users))
            server.set_identity_tokens([ua.UserNameIdentityToken])
        else:
            server.set_identity_tokens([ua.AnonymousIdentityToken])

        idx = self.idx = await server.register_namespace(NS_URI)
        r = self.reactor
        obj = await server.nodes.objects.add_object(ua.NodeId("Reactor", idx), ua.QualifiedName("Reactor", idx))

        async def var(ident, name, value, vtype, writable=False):
            node = await obj.add_variable(ua.NodeId(ident, idx), ua.QualifiedName(name, idx), ua.Variant(value, vtype))
            if writable:
                await node.set_writable()
            return node.nodeid

        self.temp_id = await var("Reactor.Temperature", "Temperature", r.x2, ua.VariantType.Double)
        self.alias_id = await var(ALIAS_ID, "TemperatureAlias", r.x2, ua.VariantType.Double)
        init_u = u_to_variant(r.u, self.u_type)
        self.cooling_id = await var("Reactor.Cooling", "Cooling", init_u.Value, self.u_type, writable=True)
        self.hb_id = await var("Reactor.Heartbeat", "Heartbeat", 0, ua.VariantType.UInt16, writable=True)
        self.hb_seen_id = await var("Reactor.HeartbeatsSeen", "HeartbeatsSeen", 0, ua.VariantType.UInt32)
        self.readonly_id = await var("Reactor.ReadOnly", "ReadOnly", TS, ua.VariantType.Double)
        self.own = {self.temp_id, self.alias_id, self.cooling_id, self.hb_id, self.hb_seen_id, self.readonly_id}

        server.set_attribute_value_setter(self.cooling_id, self.on_cooling)
        server.set_attribute_value_setter(self.hb_id, self.on_heartbeat)
        self.wrap_write()
        reject_unoffered_policies()
        self.publish_temperature(0)

    def wrap_write(self):
        """asyncua answers a client's write to a node without CurrentWrite in its AccessLevel
        with BadUserAccessDenied; OPC UA says BadNotWritable (Part 4, 7.34), which is what a
        client under test should see, so the device answers that for its own nodes."""
        service = self.server.iserver.attribute_service
        aspace = self.server.iserver.aspace
        inner = service.write

        async def write(params, user=User(role=UserRole.Admin)):
            results = [None] * len(params.NodesToWrite)
            passed = []
            for i, wv in enumerate(params.NodesToWrite):
                if user.role != UserRole.Admin and wv.AttributeId == VALUE and wv.NodeId in self.own:
                    al = aspace.read_attribute_value(wv.NodeId, ua.AttributeIds.AccessLevel)
                    if not (al.Value.Value & (1 << ua.AccessLevel.CurrentWrite)):
                        results[i] = ua.StatusCode(ua.StatusCodes.BadNotWritable)
                        continue
                passed.append(i)
            if passed:
                sub = ua.WriteParameters(NodesToWrite=[params.NodesToWrite[i] for i in passed])
                for i, res in zip(passed, await inner(sub, user=user)):
                    results[i] = res
            return results

        service.write = write

    def store(self, nodeid, dv):
        """Set a node's DataValue as it is, status and all (asyncua's own write would null
        the value of a Bad DataValue), and notify its subscriptions."""
        attval = self.server.iserver.aspace[nodeid].attributes[VALUE]
        attval.value = dv
        for handle, callback in list(attval.datachange_callbacks.items()):
            task = asyncio.get_running_loop().create_task(callback(handle, dv))
            self.tasks.add(task)
            task.add_done_callback(self.tasks.discard)

    def publish_temperature(self, j):
        a = self.args
        now = datetime.now(timezone.utc)
        if self.first_source_ts is None:
            self.first_source_ts = now
        if a.bad_every and j > 0 and j % a.bad_every == 0:
            status = ua.StatusCodes.BadSensorFailure
        elif a.uncertain_every and j > 0 and j % a.uncertain_every == 0:
            status = ua.StatusCodes.UncertainLastUsableValue
        else:
            status = ua.StatusCodes.Good
        dv = ua.DataValue(
            Value=ua.Variant(self.reactor.x2, ua.VariantType.Double),
            StatusCode=ua.StatusCode(status),
            SourceTimestamp=self.first_source_ts if a.freeze_timestamps else now,
            ServerTimestamp=now,
        )
        self.store(self.temp_id, dv)
        self.store(self.alias_id, dv)

    def on_cooling(self, node, attr, dv):
        """asyncua calls this on a client's write to Cooling, after its type check."""
        if dv.Value is None or dv.Value.Value is None:  # a Bad DataValue written: keep the last u
            return
        node.attributes[attr].value = dv
        self.reactor.written_u(variant_to_u(dv.Value.Value, self.u_type))

    def on_heartbeat(self, node, attr, dv):
        if dv.Value is None or dv.Value.Value is None:
            return
        node.attributes[attr].value = dv
        if self.reactor.written_heartbeat(dv.Value.Value):
            self.store(
                self.hb_seen_id,
                ua.DataValue(
                    Value=ua.Variant(self.reactor.heartbeats_seen, ua.VariantType.UInt32),
                    SourceTimestamp=datetime.now(timezone.utc),
                    ServerTimestamp=datetime.now(timezone.utc),
                ),
            )

    async def integrate(self):
        t0 = time.monotonic()
        j = 0
        while True:
            j += 1
            await asyncio.sleep(max(0.0, t0 + j * self.args.period - time.monotonic()))
            self.reactor.step()
            self.reactor.save()
            self.publish_temperature(j)


async def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("port", type=int)
    p.add_argument("--period", type=float, default=0.3, help="wall-clock seconds per step")
    p.add_argument("--substeps", type=int, default=1, help="Euler sub-steps per step")
    p.add_argument("--log", help="append every written u here")
    p.add_argument("--state", help="save/resume the reactor state here")
    p.add_argument("--u-type", choices=sorted(U_TYPES), default="double", help="Cooling's data type")
    p.add_argument("--bad-every", type=int, default=0, metavar="N", help="every Nth step BadSensorFailure")
    p.add_argument(
        "--uncertain-every", type=int, default=0, metavar="N", help="every Nth step UncertainLastUsableValue"
    )
    p.add_argument("--freeze-timestamps", action="store_true", help="keep the first SourceTimestamp")
    p.add_argument("--security", choices=["none", "sign-encrypt", "both"], default="none")
    p.add_argument("--cert", help="the server's certificate (DER or PEM)")
    p.add_argument("--key", help="the server's private key (PEM)")
    p.add_argument("--trusted", metavar="DIR", help="client certificates the server trusts")
    p.add_argument("--users", metavar="FILE", help="user:password lines; anonymous is then refused")
    p.add_argument("--verbose", action="store_true", help="asyncua's INFO logging on stderr")
    args = p.parse_args()
    if not (args.period > 0 and args.substeps >= 1):
        sys.exit("--period must be > 0 and --substeps >= 1")
    if args.bad_every < 0 or args.uncertain_every < 0:
        sys.exit("--bad-every and --uncertain-every must be >= 0 (0: never)")
    if args.security != "none" and not (args.cert and args.key and args.trusted):
        sys.exit(f"--security {args.security} needs --cert FILE --key FILE --trusted DIR")
    if bool(args.cert) != bool(args.key):
        sys.exit("--cert and --key go together")
    if args.trusted and not os.path.isdir(args.trusted):
        sys.exit(f"--trusted {args.trusted}: not a directory")
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="cstr_opcua_device: %(name)s: %(levelname)s: %(message)s",
    )

    reactor = Reactor(args)
    device = Device(args, reactor)
    await device.setup()
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    try:
        await device.server.start()
    except OSError as e:
        sys.exit(f"cstr_opcua_device: cannot listen on 127.0.0.1:{args.port}: {e.strerror or e}")
    task = asyncio.create_task(device.integrate())
    print(
        f"cstr_opcua_device: {device.url} period {args.period} s, {args.substeps} substeps, "
        f"u {args.u_type}, security {args.security}{', users' if args.users else ''}",
        file=sys.stderr,
        flush=True,
    )
    print(f"ready {device.url} ns={device.idx}", flush=True)
    try:
        await stop.wait()
    finally:
        task.cancel()
        reactor.save()
        await device.server.stop()
        if reactor.log:
            reactor.log.close()


if __name__ == "__main__":
    asyncio.run(main())
