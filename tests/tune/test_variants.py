"""Variants: the search space of a program, canonical forms, and variant files."""

from __future__ import annotations

import json

import pytest

import dirax as dx
from dirax.compile import compile_graph
from dirax.ir.ops import Op
from dirax.tune.variants import (
    DEFAULT_SAMPLES,
    Gene,
    Space,
    TuneError,
    fingerprint,
    load_variant,
    repair,
    save_variant,
)
from tests.tune.programs import other, stripes, tiny


@pytest.fixture(scope="module")
def space():
    return Space(compile_graph(stripes))


def test_expression_nodes_depend_on_axes_in_dfs_order(space):
    graph = space.graph
    order = [n.id for n in graph.nodes]
    assert list(space.ids) == sorted(space.ids, key=order.index)
    assert all(n.src for n in space.nodes)
    # 0.75 + 0.25 * ... has parameter-free constants folded; p.time * 1 etc. never enters
    assert not any(n.op is Op.PARAM for n in space.nodes)
    kept = set(space.ids)
    axis_free = [n for n in graph.nodes if n.src and n.id not in kept]
    for n in axis_free:  # whatever was left out reads no axis
        stack, seen = [n], set()
        while stack:
            m = stack.pop()
            assert m.op is not Op.AXIS
            stack += [s for s in m.src if s.id not in seen]
            seen.update(s.id for s in m.src)


def test_subtrees_hold_the_node_and_its_expression_sources(space):
    for k, node in enumerate(space.nodes):
        sub = space.subtrees[k]
        assert k in sub and max(sub) == k  # post-order: sources come first
        for s in node.src:
            if s.id in space.position:
                assert set(space.subtrees[space.position[s.id]]) <= set(sub)


def test_repair_canonical_form(space):
    n = len(space)
    raw = tuple(Gene("dorn", 16, "affine") for _ in range(n))
    fixed = repair(space, raw)
    assert all(g == Gene("dorn") for g in fixed)  # no samples, no rho off mc / gaussian
    gauss = repair(space, tuple(Gene("gaussian", 4, "affine") for _ in range(n)))
    for g, binary in zip(gauss, space.binary, strict=True):
        assert g.samples == 0 and g.rho == ("affine" if binary else "zero")
    assert repair(space, fixed) == fixed


def test_repair_gives_a_connected_mc_group_its_roots_count(space):
    n = len(space)
    genes = [Gene("mc", 2) for _ in range(n)]
    genes[-1] = Gene("mc", 32)  # the last node in DFS order is the output: the group's root
    fixed = repair(space, tuple(genes))
    assert {g.samples for g in fixed} == {32}
    genes[-1] = Gene("none")  # root not MC: the group keeps its own root's count
    fixed = repair(space, tuple(genes))
    assert all(g.samples in (2, 0) for g in fixed)
    assert DEFAULT_SAMPLES == 8


def test_variant_file_round_trip(tmp_path, space):
    genes = [Gene("gaussian", 0, "constant"), Gene("mc", 16), Gene("dorn"), Gene("none")]
    variant = repair(space, tuple(genes[k % 4] for k in range(len(space))))
    path = save_variant(tmp_path / "v.json", space, variant, error=0.5, time=3.0)
    loaded, data = load_variant(path, Space(compile_graph(stripes)))
    assert loaded == variant
    assert data["error"] == 0.5 and data["program"] == "stripes"


def test_fingerprint_is_structural():
    again = dx.program(params={"time": dx.param(0.5, lo=0.0, hi=1.0)})(stripes.fn)
    assert fingerprint(compile_graph(again)) == fingerprint(compile_graph(stripes))
    assert fingerprint(compile_graph(other)) != fingerprint(compile_graph(stripes))


def test_a_variant_for_another_program_is_refused(tmp_path, space):
    path = save_variant(tmp_path / "v.json", space, space.uniform(Gene("dorn")))
    with pytest.raises(TuneError, match="tuned for program 'stripes'.*not for 'tiny'"):
        load_variant(path, Space(compile_graph(tiny)))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["nodes"][0].update(rule="blur"), "unknown smoothing rule 'blur'"),
        (lambda d: d["nodes"][0].update(rule="mc:3"), "MC sample counts"),
        (lambda d: d["nodes"][0].update(rule="dorn:4"), "only the 'mc' rule"),
        (lambda d: d["nodes"].pop(), "nodes, the program has"),
        (lambda d: d["nodes"][0].update(rule="linear"), "a variant assigns one of"),
        (lambda d: d.pop("format"), "not a dirax variant file"),
    ],
)
def test_bad_variant_files(tmp_path, space, edit, message):
    path = save_variant(tmp_path / "v.json", space, space.uniform(Gene("gaussian")))
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(TuneError, match=message):
        load_variant(path, space)


def test_malformed_and_missing_files(tmp_path, space):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(TuneError, match="invalid JSON"):
        load_variant(bad, space)
    with pytest.raises(TuneError, match="does not exist"):
        load_variant(tmp_path / "missing.json", space)


def test_space_rules_are_checked():
    with pytest.raises(TuneError, match="subset"):
        Space(compile_graph(tiny), ("gaussian", "blur"))
