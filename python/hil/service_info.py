"""What an existing publish-subscribe service offers, for the messages of a failed open.

iceoryx2 0.10's Python binding gives a service's static configuration only through a port
factory, that is after a successful open; ``TypeDetail`` has setters only. What it does
give for any existing service is ``Service.details(name, config, pattern, service_type)``,
whose ``str`` is the Rust ``Debug`` text of ``ServiceDetails``: the iceoryx2 version that
created it, its QoS and the payload's type name, size and alignment. This module reads
those from that text (the version is pinned, so the text's shape is fixed); when it cannot
be read the callers say what is known without it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import iceoryx2 as iox


@dataclass(frozen=True)
class TypeInfo:
    """A payload type as iceoryx2 checks it: name, size and alignment (bytes)."""

    name: str
    size: int
    alignment: int

    def __str__(self) -> str:
        return f"`{self.name}` ({self.size} bytes, alignment {self.alignment})"


@dataclass(frozen=True)
class PubSubInfo:
    """The static configuration of an existing publish-subscribe service."""

    iceoryx2_version: str | None
    max_publishers: int | None
    max_subscribers: int | None
    history_size: int | None
    subscriber_max_buffer_size: int | None
    payload: TypeInfo | None
    user_header: TypeInfo | None


_TYPE = (
    r"{field}: TypeDetail \{{\s*variant: \w+,\s*type_name: StaticString<\d+> \{{ len: \d+, "
    r'data: "(?P<name>(?:[^"\\]|\\.)*)" \}},\s*size: (?P<size>\d+),\s*alignment: (?P<align>\d+)'
)


def _type(text: str, field: str) -> TypeInfo | None:
    m = re.search(_TYPE.format(field=field), text)
    if m is None:
        return None
    return TypeInfo(m["name"].encode().decode("unicode_escape"), int(m["size"]), int(m["align"]))


def _number(text: str, key: str) -> int | None:
    m = re.search(rf"\b{key}: (\d+),", text)
    return int(m[1]) if m else None


def parse_details(text: str) -> PubSubInfo:
    """Read a ``ServiceDetails`` Debug text; fields that cannot be found are ``None``."""
    v = re.search(r"iceoryx2_version: PackageVersion \{\s*major: (\d+),\s*minor: (\d+),\s*patch: (\d+)", text)
    return PubSubInfo(
        iceoryx2_version=f"{v[1]}.{v[2]}.{v[3]}" if v else None,
        max_publishers=_number(text, "max_publishers"),
        max_subscribers=_number(text, "max_subscribers"),
        history_size=_number(text, "history_size"),
        subscriber_max_buffer_size=_number(text, "subscriber_max_buffer_size"),
        payload=_type(text, "payload"),
        user_header=_type(text, "user_header"),
    )


def pubsub_info(name: str, config: iox.config.Config) -> PubSubInfo | None:
    """The static configuration of the publish-subscribe service ``name`` in the domain of
    ``config``; ``None`` if it does not exist or its details cannot be read."""
    try:
        details = iox.Service.details(
            iox.ServiceName.new(name), config, iox.MessagingPattern.PublishSubscribe, iox.ServiceType.Ipc
        )
    except Exception:  # noqa: BLE001 - any failure only means "not known"
        return None
    if details is None:
        return None
    return parse_details(str(details))
