#!/usr/bin/env python3
"""Self-signed OPC UA application certificates for tools/cstr_opcua_device.py and its tests.

Generated with the `cryptography` package (a dependency of asyncua, so the venv that runs
the device has it): RSA 2048, SHA-256, valid from yesterday for one year, each with
SubjectAltName URI = the application URI (the server's also DNS and IP names), keyUsage
digitalSignature, nonRepudiation, keyEncipherment, dataEncipherment and extendedKeyUsage
serverAuth, clientAuth (what OPC UA Part 6 asks of an application instance certificate).

    python3 tools/opcua_certs.py OUTDIR [--client-uri URI] [--server-uri URI] [--hostname 127.0.0.1]

Writes into OUTDIR (created if missing; existing files are overwritten):
    server.der  server.pem  server_key.pem              the device's own (--cert/--key)
    client.der  client.pem  client_key.pem              a client the device trusts
    wrong_client.der  wrong_client.pem  wrong_client_key.pem
                                                       a client it does not (negative tests;
                                                       same application URI as client)
    trusted/client.der                                 the device's --trusted DIR
    thumbprints.txt                                    `name thumbprint` per certificate

Certificates are DER (.der) with PEM copies (.pem); keys are unencrypted PKCS#8 PEM. The
SHA-1 thumbprint (lower-case hex of the SHA-1 of the DER, as OPC UA uses it) of each
certificate is printed to stdout as `name thumbprint` and written to thumbprints.txt.
"""

import argparse
import datetime
import ipaddress
import os
import socket
import sys

try:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import rsa
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
except ImportError as e:
    print(
        f"opcua_certs.py: needs the cryptography package ({e}); it comes with asyncua: "
        "python3 -m pip install asyncua==2.1.0",
        file=sys.stderr,
    )
    sys.exit(2)


def make_cert(common_name, app_uri, dns=(), ips=()):
    """A self-signed application instance certificate and its key."""
    key = rsa.generate_private_key(public_exponent=65537, key_size=2048)
    name = x509.Name(
        [
            x509.NameAttribute(NameOID.COMMON_NAME, common_name),
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, "hil-stack test"),
        ]
    )
    now = datetime.datetime.now(datetime.timezone.utc)
    san = [x509.UniformResourceIdentifier(app_uri)]
    san += [x509.DNSName(d) for d in dict.fromkeys(dns)]
    san += [x509.IPAddress(ipaddress.ip_address(i)) for i in dict.fromkeys(ips)]
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(days=1))
        .not_valid_after(now - datetime.timedelta(days=1) + datetime.timedelta(days=365))
        .add_extension(x509.SubjectAlternativeName(san), critical=False)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=True,  # nonRepudiation
                key_encipherment=True,
                data_encipherment=True,
                key_agreement=False,
                key_cert_sign=False,
                crl_sign=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(
            x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
            critical=False,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    return cert, key


def write(outdir, name, cert, key):
    der = cert.public_bytes(serialization.Encoding.DER)
    with open(os.path.join(outdir, f"{name}.der"), "wb") as fh:
        fh.write(der)
    with open(os.path.join(outdir, f"{name}.pem"), "wb") as fh:
        fh.write(cert.public_bytes(serialization.Encoding.PEM))
    path = os.path.join(outdir, f"{name}_key.pem")
    with open(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600), "wb") as fh:
        fh.write(
            key.private_bytes(
                serialization.Encoding.PEM,
                serialization.PrivateFormat.PKCS8,
                serialization.NoEncryption(),
            )
        )
    return der


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("outdir")
    p.add_argument("--client-uri", default="urn:hil:cstr:client", help="the client's application URI")
    p.add_argument("--server-uri", default="urn:hil:cstr:server", help="the device's application URI")
    p.add_argument("--hostname", default="127.0.0.1", help="the device's host name or IP address")
    args = p.parse_args()

    os.makedirs(os.path.join(args.outdir, "trusted"), exist_ok=True)
    dns, ips = [], []
    try:
        ips.append(str(ipaddress.ip_address(args.hostname)))
    except ValueError:
        dns.append(args.hostname)
    # asyncua's server warns unless socket.gethostname() is among the DNS names
    dns += ["localhost", socket.gethostname()]
    ips.append("127.0.0.1")

    made = {
        "server": make_cert("hil cstr opcua device", args.server_uri, dns, ips),
        "client": make_cert("hil opcua client", args.client_uri),
        "wrong_client": make_cert("hil opcua client (untrusted)", args.client_uri),
    }
    lines = []
    for name, (cert, key) in made.items():
        der = write(args.outdir, name, cert, key)
        if name == "client":
            with open(os.path.join(args.outdir, "trusted", "client.der"), "wb") as fh:
                fh.write(der)
        lines.append(f"{name} {cert.fingerprint(hashes.SHA1()).hex()}")
    with open(os.path.join(args.outdir, "thumbprints.txt"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)


if __name__ == "__main__":
    main()
