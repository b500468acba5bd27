"""Bounded reading of files that come from users: bytes, YAML, ``.npz`` archives.

Every reader refuses, with one line naming the file, the field and the limit, before doing the
work: files that are not regular files (``/dev/zero``, a FIFO, a folder), files larger than a
limit, YAML whose aliases expand beyond a node count ("billion laughs") and ``.npz`` members
whose headers claim more bytes than allowed or hold Python objects. Nothing here unpickles.
"""

from __future__ import annotations

import math
import os
import reprlib
import stat
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rldwa.errors import RldwaError

#: Bytes read from a YAML file (scenario, map metadata, parameters).
MAX_YAML_BYTES = 4 * 1024 * 1024
#: Nodes a YAML document may expand to, aliases counted each time they are used.
MAX_YAML_NODES = 200_000
#: Bytes read from a map image (PGM/PNG); a 10,000 x 10,000 PGM is 100 MB.
MAX_IMAGE_BYTES = 128 * 1024 * 1024
#: Bytes the arrays of a policy ``.npz`` may hold once loaded.
MAX_POLICY_ARRAY_BYTES = 256 * 1024 * 1024


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlevel = 3


def short(value: Any, limit: int = 60) -> str:
    """A repr of ``value`` of at most ``limit`` characters, built without walking all of it
    (:mod:`reprlib`: a billion-laughs list costs a few elements, not the whole tree)."""
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_bytes(path: str | Path, limit: int, what: str = "file") -> bytes:
    """Read a regular file of at most ``limit`` bytes.

    Raises
    ------
    RldwaError
        Missing, unreadable, not a regular file (a device, FIFO or folder), or larger than
        ``limit`` (the message names the limit).
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise RldwaError(f"{what} not found: {p}") from None
    except OSError as exc:
        raise RldwaError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise RldwaError(f"{what} {p} is not a regular file")
        if st.st_size > limit:
            raise RldwaError(f"{what} {p} is {st.st_size} bytes, more than the limit of {limit}")
        chunks = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise RldwaError(f"{what} {p} is larger than the limit of {limit} bytes")
        return b"".join(chunks)
    except OSError as exc:
        raise RldwaError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def check_regular_file(path: str | Path, limit: int, what: str = "file") -> int:
    """The size of a regular file of at most ``limit`` bytes (for readers that open it
    themselves, e.g. Pillow); raises :class:`RldwaError` otherwise."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise RldwaError(f"{what} not found: {p}") from None
    except OSError as exc:
        raise RldwaError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise RldwaError(f"{what} {p} is not a regular file")
    if st.st_size > limit:
        raise RldwaError(f"{what} {p} is {st.st_size} bytes, more than the limit of {limit}")
    return int(st.st_size)


def read_text(path: str | Path, limit: int = MAX_YAML_BYTES, what: str = "file") -> str:
    """:func:`read_bytes` decoded as UTF-8 (an error naming the file when it is not text)."""
    raw = read_bytes(path, limit, what)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise RldwaError(f"{what} {path} is not UTF-8 text") from None


#: libyaml's parser when PyYAML was built with it (several times faster), else pure Python.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _expanded_size(node: yaml.Node, limit: int) -> int:
    """Nodes of ``node`` with every alias expanded; stops as soon as ``limit`` is passed."""
    memo: dict[int, int] = {}
    active: set[int] = set()

    def size(n: yaml.Node) -> int:
        key = id(n)
        if key in memo:
            return memo[key]
        if key in active:
            raise RldwaError("YAML holds a recursive alias")
        active.add(key)
        total = 1
        if isinstance(n, yaml.SequenceNode):
            for child in n.value:
                total += size(child)
                if total > limit:
                    break
        elif isinstance(n, yaml.MappingNode):
            for k, v in n.value:
                total += size(k) + size(v)
                if total > limit:
                    break
        active.discard(key)
        memo[key] = total
        return total

    return size(node)


def load_yaml(text: str, source: str | Path = "YAML", max_nodes: int = MAX_YAML_NODES,
              what: str = "") -> Any:
    """``yaml.safe_load`` with a bound on the expanded document size.

    Raises
    ------
    RldwaError
        Not YAML (first line of the parser's message), a recursive alias, or more than
        ``max_nodes`` nodes once aliases are expanded.
    """
    head = f"cannot read {what} {source}: " if what else f"{source}: "
    loader = _LOADER(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        n = _expanded_size(node, max_nodes)
        if n > max_nodes:
            raise RldwaError(f"{head}YAML expands to more than {max_nodes} nodes "
                             f"(aliases counted each time they are used; limit {max_nodes})")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RldwaError(f"{head}not valid YAML: {first[:200]}") from None
    except RecursionError:
        raise RldwaError(f"{head}YAML is nested too deeply") from None
    except RldwaError as exc:
        raise RldwaError(str(exc) if str(source) in str(exc) else f"{head}{exc}") from None
    finally:
        loader.dispose()


def load_yaml_file(path: str | Path, what: str = "YAML file",
                   limit: int = MAX_YAML_BYTES) -> Any:
    """Read (bounded, regular files only) and parse (bounded) a YAML file."""
    return load_yaml(read_text(path, limit, what), path, what=what)


def npz_header_bytes(path: str | Path, limit: int, what: str = "archive") -> dict[str, tuple]:
    """Check the members of an ``.npz`` from their headers alone, before loading any array.

    Returns
    -------
    dict
        Member name (without ``.npy``) -> ``(shape, dtype)``.

    Raises
    ------
    RldwaError
        Not a zip of ``.npy`` members, a member holding Python objects, a malformed header, or
        headers (or compressed members) claiming more than ``limit`` bytes in total.
    """
    p = Path(path)
    out: dict[str, tuple] = {}
    total = 0
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
            if len(infos) > 1000:
                raise RldwaError(f"{what} {p} has {len(infos)} members (limit 1000)")
            for info in infos:
                if not info.filename.endswith(".npy"):
                    raise RldwaError(f"{what} {p}: member {info.filename[:60]!r} is not .npy")
                if info.file_size > limit:
                    raise RldwaError(f"{what} {p}: member {info.filename[:60]!r} is "
                                     f"{info.file_size} bytes, more than the limit of {limit}")
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
                    else:
                        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
                if dtype.hasobject:
                    raise RldwaError(f"{what} {p}: member {info.filename[:60]!r} holds Python "
                                     f"objects (refused)")
                nbytes = math.prod(int(s) for s in shape) * dtype.itemsize
                total += nbytes
                if total > limit:
                    raise RldwaError(f"{what} {p}: array {info.filename[:-4][:60]!r} claims "
                                     f"shape {tuple(shape)!s:.60} ({nbytes} bytes); the archive "
                                     f"may hold at most {limit} bytes")
                out[info.filename[:-4]] = (tuple(int(s) for s in shape), dtype)
    except (OSError, zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise RldwaError(f"cannot read {what} {p}: {str(exc)[:200]}") from None
    return out


def load_npz(path: str | Path, limit: int, what: str = "archive") -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` (``allow_pickle=False``) after :func:`npz_header_bytes`."""
    p = Path(path)
    check_regular_file(p, max(limit, 1 << 20) * 2, what)
    npz_header_bytes(p, limit, what)
    try:
        with np.load(p, allow_pickle=False) as data:
            return {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise RldwaError(f"cannot read {what} {p}: {str(exc)[:200]}") from None
