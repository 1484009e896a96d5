from pathlib import Path

from swarm_nf_ros.sweep.run import plan
from swarm_nf_ros.sweep.spec import load_spec
from swarm_nf_ros.sweep.store import CellStore, key_digest
from swarm_nf_ros.sweep.version import code_version

SPEC = "scenarios: [paper-a]\nvariants: {a: [], b: [learner.gamma=0.95]}\nseeds: [0, 1]\n"


def _swept(tmp_path: Path):
    """A SPEC planned once and its cells filed (with stand-in runs): what plan sees later."""
    spec_path = tmp_path / "s.yaml"
    spec_path.write_text(SPEC)
    spec = load_spec(spec_path)
    store = CellStore(tmp_path / "out")
    identity = code_version().identity()
    first = plan(spec, store, identity)
    for digest, (key, _) in first.todo.items():
        store.put(digest, key, {"seed": key["seed"]}, {"address": "here"}, None)
    first.manifest.write()
    return spec, store, identity, first


def test_cells_are_found_by_key_and_a_damaged_or_foreign_file_is_run_again(tmp_path):
    spec, store, identity, first = _swept(tmp_path)
    assert len(first.todo) == 4 and first.reused == 0
    assert plan(spec, store, identity).todo == {}
    digests = list(first.todo)
    store.path(digests[0]).write_text('{"digest": "')  # cut short
    other = store.get(digests[2])
    other["key"]["seed"] = 7  # a file that claims a key it is not filed under
    store.path(digests[1]).write_text(__import__("json").dumps(other))
    again = plan(spec, store, identity)
    assert sorted(again.todo) == sorted(digests[:2])
    assert all(key_digest(key) == d for d, (key, _) in again.todo.items())


def test_changed_code_runs_every_cell_again_and_says_what_changed(tmp_path):
    spec, store, identity, _ = _swept(tmp_path)
    newer = dict(identity, sources="f" * 64)
    later = plan(spec, store, newer)
    assert len(later.todo) == 4 and later.superseded == 4
    notes = {e.superseded[0] for e in later.manifest}
    assert notes == {f"code changed: sources {identity['sources'][:12]} -> ffffffffffff"}
