"""Protobuf message classes from a ``.proto`` file at import, with no generated code and no ``protoc``.

The ``.proto`` file stays the one description of the wire format (``egm.proto`` beside this module), and
no ``*_pb2.py`` pins the protobuf runtime to the generator's version.  Only the proto2 subset such schemas
use is read: ``syntax``, ``package``, (nested) ``message`` and ``enum``, and fields ``optional``,
``required`` or ``repeated`` of a scalar, message or enum type with an optional ``[default = ...]``.
Anything else is a :class:`ProtoSchemaError` naming the file and the token, so a schema that needs more
fails at import, loudly, instead of being misread.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

_TOKEN = re.compile(r'\s+|//[^\n]*|/\*.*?\*/|("[^"\n]*")|([A-Za-z_][\w.]*|-?\d+(?:\.\d*)?|[{}=;\[\]])', re.S)
_F = descriptor_pb2.FieldDescriptorProto
_SCALARS = {"double": _F.TYPE_DOUBLE, "float": _F.TYPE_FLOAT, "int32": _F.TYPE_INT32, "int64": _F.TYPE_INT64,
            "uint32": _F.TYPE_UINT32, "uint64": _F.TYPE_UINT64, "sint32": _F.TYPE_SINT32,
            "sint64": _F.TYPE_SINT64, "bool": _F.TYPE_BOOL, "string": _F.TYPE_STRING, "bytes": _F.TYPE_BYTES,
            "fixed32": _F.TYPE_FIXED32, "fixed64": _F.TYPE_FIXED64}
_LABELS = {"optional": _F.LABEL_OPTIONAL, "required": _F.LABEL_REQUIRED, "repeated": _F.LABEL_REPEATED}


class ProtoSchemaError(ValueError):
    """A ``.proto`` file outside the subset this reader understands."""


@dataclass
class _Field:
    label: str
    type: str
    name: str
    number: int
    default: str | None = None


@dataclass
class _Message:
    name: str
    fields: list[_Field] = field(default_factory=list)
    messages: list[_Message] = field(default_factory=list)
    enums: dict[str, list[tuple[str, int]]] = field(default_factory=dict)


class _Reader:
    def __init__(self, text: str, where: str) -> None:
        self.where = where
        self.tokens: list[str] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if m is None:
                raise ProtoSchemaError(f"{where}: cannot read {text[pos:pos + 20]!r}")
            tok = m.group(1) or m.group(2)
            if tok:
                self.tokens.append(tok)
            pos = m.end()
        self.i = 0

    def next(self, expect: str | None = None) -> str:
        if self.i >= len(self.tokens):
            raise ProtoSchemaError(f"{self.where}: ends early" + (f", expected {expect!r}" if expect else ""))
        tok = self.tokens[self.i]
        self.i += 1
        if expect is not None and tok != expect:
            raise ProtoSchemaError(f"{self.where}: expected {expect!r}, got {tok!r}")
        return tok

    def peek(self) -> str | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def enum_body(self) -> list[tuple[str, int]]:
        self.next("{")
        values = []
        while (tok := self.next()) != "}":
            self.next("=")
            values.append((tok, int(self.next())))
            self.next(";")
        return values

    def message_body(self, name: str) -> _Message:
        msg = _Message(name)
        self.next("{")
        while (tok := self.next()) != "}":
            if tok == "message":
                sub = self.next()
                msg.messages.append(self.message_body(sub))
            elif tok == "enum":
                sub = self.next()
                msg.enums[sub] = self.enum_body()
            elif tok in _LABELS:
                type_, fname = self.next(), self.next()
                self.next("=")
                f = _Field(tok, type_, fname, int(self.next()))
                if self.peek() == "[":
                    self.next("[")
                    self.next("default")
                    self.next("=")
                    f.default = self.next().strip('"')
                    self.next("]")
                self.next(";")
                msg.fields.append(f)
            else:
                raise ProtoSchemaError(f"{self.where}: {tok!r} in message {name} is not supported")
        return msg


def _names(msg: _Message, prefix: str, out: dict[str, str]) -> None:
    """Every message and enum's full name (``.pkg.Outer.Inner``) mapped to 'message' or 'enum'."""
    full = f"{prefix}.{msg.name}"
    out[full] = "message"
    for e in msg.enums:
        out[f"{full}.{e}"] = "enum"
    for sub in msg.messages:
        _names(sub, full, out)


def _build(msg: _Message, scope: str, kinds: dict[str, str], where: str) -> descriptor_pb2.DescriptorProto:
    full = f"{scope}.{msg.name}"
    out = descriptor_pb2.DescriptorProto(name=msg.name)
    for ename, values in msg.enums.items():
        e = out.enum_type.add(name=ename)
        for vname, number in values:
            e.value.add(name=vname, number=number)
    for f in msg.fields:
        fd = out.field.add(name=f.name, number=f.number, label=_LABELS[f.label])
        if f.type in _SCALARS:
            fd.type = _SCALARS[f.type]
        else:
            # innermost scope first, as protoc resolves a relative type name
            parts = full.split(".")
            candidates = [".".join([*parts[:k], f.type]) for k in range(len(parts), 0, -1)]
            found = next((c for c in candidates if c in kinds), None)
            if found is None:
                raise ProtoSchemaError(f"{where}: type {f.type!r} of {msg.name}.{f.name} is not defined")
            fd.type = _F.TYPE_MESSAGE if kinds[found] == "message" else _F.TYPE_ENUM
            fd.type_name = found
        if f.default is not None:
            fd.default_value = f.default
    for sub in msg.messages:
        out.nested_type.append(_build(sub, full, kinds, where))
    return out


def load_messages(path: Path) -> dict[str, Any]:
    """The message classes of a ``.proto`` file, by their unqualified top-level names."""
    where = str(path)
    r = _Reader(path.read_text(encoding="utf-8"), where)
    package, messages = "", []
    top_enums: dict[str, list[tuple[str, int]]] = {}
    while (tok := r.peek()) is not None:
        r.next()
        if tok == "syntax":
            r.next("=")
            if (syntax := r.next().strip('"')) != "proto2":
                raise ProtoSchemaError(f"{where}: syntax {syntax!r}; only proto2 is read")
            r.next(";")
        elif tok == "package":
            package = r.next()
            r.next(";")
        elif tok == "message":
            messages.append(r.message_body(r.next()))
        elif tok == "enum":
            top_enums[r.next()] = r.enum_body()
        else:
            raise ProtoSchemaError(f"{where}: {tok!r} at top level is not supported")
    scope = "." + package if package else ""
    kinds = {f"{scope}.{e}": "enum" for e in top_enums}
    for m in messages:
        _names(m, scope, kinds)
    proto = descriptor_pb2.FileDescriptorProto(name=path.name, package=package, syntax="proto2")
    for ename, values in top_enums.items():
        e = proto.enum_type.add(name=ename)
        for vname, number in values:
            e.value.add(name=vname, number=number)
    for m in messages:
        proto.message_type.append(_build(m, scope, kinds, where))
    pool = descriptor_pool.DescriptorPool()
    pool.Add(proto)
    prefix = package + "." if package else ""
    make = getattr(message_factory, "GetMessageClass", None)
    if make is None:  # protobuf < 4.22
        make = message_factory.MessageFactory(pool).GetPrototype
    return {m.name: make(pool.FindMessageTypeByName(prefix + m.name)) for m in messages}
