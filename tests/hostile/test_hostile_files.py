"""Hostile files through the CLI: each refused in one line (exit 2) before any work.

All cases run in one subprocess (``run_group``) under the memory cap of ``conftest.MEM_CAP``
and a per-case time limit: a case that tried to build a 10^18-cell map, expand a billion
laughs or read ``/dev/zero`` would die of ``MemoryError`` or time out instead of passing.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _hostile import assert_refused, listing, run_group

SCEN = """name: t
map: {map}
robot: {{start: [1.0, 1.0, 0.0]}}
person: {{route: [[2.5, 1.0], [3.0, 1.0]]}}
duration: {duration}
"""
INLINE = "{size: [4, 2], resolution: 0.05, obstacles: [%s]}"
MAPYAML = "image: {image}\nresolution: {res}\norigin: {origin}\n"


def _scenario(d: Path, name: str, map_: str = INLINE % "", duration: str = "5") -> str:
    p = d / f"{name}.yaml"
    p.write_text(SCEN.format(map=map_, duration=duration))
    return str(p)


def _laughs(levels: int = 9) -> str:
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        refs = ",".join([f"*a{i - 1}"] * 10)
        lines.append(f"a{i}: &a{i} [{refs}]")
    return "\n".join(lines) + "\n"


def _policy(d: Path, name: str, card_edit: dict[str, Any] | None = None,
            arrays: dict[str, np.ndarray] | None = None, raw_npz: bytes | None = None) -> str:
    from rldwa.control.policy import default_policy_path

    src = default_policy_path()
    card = json.loads(src.with_suffix(".json").read_text())
    npz = d / f"{name}.npz"
    if raw_npz is not None:
        npz.write_bytes(raw_npz)
    elif arrays is not None:
        np.savez(npz, **arrays)
    else:
        npz.write_bytes(src.read_bytes())
    for dotted, value in (card_edit or {}).items():
        obj = card
        *head, last = dotted.split(".")
        for k in head:
            obj = obj[k]
        obj[last] = value
    card["weights_sha256"] = hashlib.sha256(npz.read_bytes()).hexdigest()
    npz.with_suffix(".json").write_text(json.dumps(card))
    return str(npz)


def _npz_claiming(shape: tuple[int, ...]) -> bytes:
    """An .npz whose ``w0`` header claims ``shape`` (float32) but holds 12 bytes."""
    buf = io.BytesIO()
    hdr = {"descr": "<f4", "fortran_order": False, "shape": shape}
    body = io.BytesIO()
    np.lib.format.write_array_header_1_0(body, hdr)
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("w0.npy", body.getvalue() + b"\0" * 12)
    return buf.getvalue()


def _png(path: Path, w: int, h: int) -> None:
    """A 1-bit PNG of w x h pixels (tiny on disk: all zeros compress away)."""
    import struct
    import zlib

    row = b"\0" + b"\0" * ((w + 7) // 8)
    comp = zlib.compressobj(9)
    data = b"".join(comp.compress(row) for _ in range(h)) + comp.flush()

    def chunk(tag: bytes, payload: bytes) -> bytes:
        return (struct.pack(">I", len(payload)) + tag + payload
                + struct.pack(">I", zlib.crc32(tag + payload) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", w, h, 1, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", data)
                     + chunk(b"IEND", b""))


def _cases(d: Path) -> dict[str, tuple[list[str], str]]:
    """Case id -> (argv, pattern the one stderr line must contain)."""
    out = str(d / "out.png")
    cases: dict[str, tuple[list[str], str]] = {}

    def show(cid: str, scenario: str, pattern: str) -> None:
        cases[cid] = (["show", scenario, "--out", out], pattern)

    laughs = d / "laughs.yaml"
    laughs.write_text(_laughs())
    show("billion_laughs", str(laughs), "YAML expands to more than 200000 nodes")
    show("dev_zero_scenario", "/dev/zero", "is not a regular file")
    fifo = d / "fifo.yaml"
    os.mkfifo(fifo)
    show("fifo_scenario", str(fifo), "is not a regular file")
    big = d / "big.yaml"
    big.write_bytes(b"# " + b"x" * (5 * 1024 * 1024))
    show("oversized_yaml", str(big), "more than the limit of 4194304")

    (d / "m_zero.yaml").write_text(MAPYAML.format(image="/dev/zero", res=0.05,
                                                  origin="[0, 0, 0]"))
    show("map_image_dev_zero", _scenario(d, "s_zero", "m_zero.yaml"), "is not a regular file")
    os.mkfifo(d / "img.png")
    (d / "m_fifo.yaml").write_text(MAPYAML.format(image="img.png", res=0.05, origin="[0, 0, 0]"))
    show("map_image_fifo", _scenario(d, "s_fifo", "m_fifo.yaml"), "is not a regular file")
    (d / "m_bool.yaml").write_text(MAPYAML.format(image="x.pgm", res=0.05, origin="[true, false]"))
    show("origin_bools", _scenario(d, "s_bool", "m_bool.yaml"), "'origin' must be [x, y, yaw]")
    (d / "m_res.yaml").write_text(MAPYAML.format(image="x.pgm", res=1e-6, origin="[0, 0, 0]"))
    show("map_resolution_1e-6", _scenario(d, "s_res", "m_res.yaml"), "'resolution' must be")

    (d / "p2.pgm").write_bytes(b"P2\n2 1\n255\n0 100000000000000000000\n")
    (d / "m_p2.yaml").write_text(MAPYAML.format(image="p2.pgm", res=0.05, origin="[0, 0, 0]"))
    show("pgm_pixel_1e20", _scenario(d, "s_p2", "m_p2.yaml"), "pixel value out of range")
    (d / "p5.pgm").write_bytes(b"P5\n200000 200000\n255\n" + b"\0" * 16)
    (d / "m_p5.yaml").write_text(MAPYAML.format(image="p5.pgm", res=0.05, origin="[0, 0, 0]"))
    show("pgm_header_4e10_cells", _scenario(d, "s_p5", "m_p5.yaml"), "more than the limit of")
    _png(d / "bomb.png", 20000, 20000)
    (d / "m_bomb.yaml").write_text(MAPYAML.format(image="bomb.png", res=0.05,
                                                  origin="[0, 0, 0]"))
    show("png_decompression_bomb", _scenario(d, "s_bomb", "m_bomb.yaml"),
         "decompression bomb")
    _png(d / "large.png", 5000, 5000)
    (d / "m_large.yaml").write_text(MAPYAML.format(image="large.png", res=0.05,
                                                   origin="[0, 0, 0]"))
    show("png_25e6_cells", _scenario(d, "s_large", "m_large.yaml"), "16000000")

    show("inline_map_1e9_m", _scenario(d, "s_1e9", "{size: [1.0e+9, 1.0e+9], resolution: 0.05}"),
         "map.size = 1e+09 exceeds the limit")
    show("inline_map_cells", _scenario(d, "s_cells", "{size: [1.0e+5, 1.0e+5], resolution: 0.05}"),
         "more than the limit of 16000000")
    show("inline_resolution_1e-6", _scenario(d, "s_ires", "{size: [4, 2], resolution: 1.0e-6}"),
         "resolution must lie in")
    show("duration_1e12", _scenario(d, "s_dur", duration="1.0e+12"),
         "duration = 1e+12 exceeds the limit of 3600")
    show("nan_obstacle", _scenario(d, "s_nan", INLINE % "{circle: [.nan, 1, 0.3]}"),
         "finite numbers")
    show("negative_radius", _scenario(d, "s_neg", INLINE % "{circle: [2, 1.5, -0.3]}"),
         "circle radius must be positive")
    many = ", ".join(["{rect: [0, 0, 0.1, 0.1]}"] * 2001)
    show("too_many_obstacles", _scenario(d, "s_many", INLINE % many),
         "more than the limit of 2000")

    ev = ["evaluate", "--scenario", "s1-u-path", "--controller", "omni-rl", "--runs", "1",
          "--quiet", "--policy"]
    cases["policy_scale_nan"] = ([*ev, _policy(d, "nan", {"action.scale": float("nan")})],
                                 "action.scale must be a number in (0, 100]")
    cases["policy_obs_kind"] = ([*ev, _policy(d, "kind", {"obs.kind": "foo"})],
                                "obs.kind must be one of paper, lidar36")
    cases["policy_obs_low"] = ([*ev, _policy(d, "low", {"obs.low": 5})],
                               "obs.low must be a list of")
    cases["policy_npz_1e11_rows"] = (
        [*ev, _policy(d, "huge", raw_npz=_npz_claiming((100_000_000_000, 3)))],
        "claims shape (100000000000, 3)")
    cases["policy_pickled_npz"] = (
        [*ev, _policy(d, "pick", arrays={"w0": np.array([object()], dtype=object)})],
        "holds Python objects")
    return cases


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    d = tmp_path_factory.mktemp("hostile")
    cases = _cases(d)
    before = listing(d)
    got = run_group([{"argv": argv, "cwd": str(d), "timeout": 30} for argv, _ in cases.values()])
    return {"cases": cases, "got": dict(zip(cases, got, strict=True)), "dir": d,
            "before": before, "after": listing(d)}


CASE_IDS = ["billion_laughs", "dev_zero_scenario", "fifo_scenario", "oversized_yaml",
            "map_image_dev_zero", "map_image_fifo", "origin_bools", "map_resolution_1e-6",
            "pgm_pixel_1e20", "pgm_header_4e10_cells", "png_decompression_bomb",
            "png_25e6_cells", "inline_map_1e9_m", "inline_map_cells", "inline_resolution_1e-6",
            "duration_1e12", "nan_obstacle", "negative_radius", "too_many_obstacles",
            "policy_scale_nan", "policy_obs_kind", "policy_obs_low", "policy_npz_1e11_rows",
            "policy_pickled_npz"]


@pytest.mark.parametrize("cid", CASE_IDS)
def test_refused_in_one_line(results: dict[str, Any], cid: str) -> None:
    _, pattern = results["cases"][cid]
    r = results["got"][cid]
    line = assert_refused(r, re.escape(pattern))
    assert len(line) < 400  # no huge repr in the message
    assert r["seconds"] < 20, r


def test_every_case_is_listed_and_nothing_left_behind(results: dict[str, Any]) -> None:
    assert sorted(CASE_IDS) == sorted(results["cases"])
    assert results["after"] == results["before"]

