"""The learner's results stay the same: fixed-seed rollouts against the outputs in tests/data/golden.

Seven files were recorded from the pure-Python learner that came before the compiled one
(paper-a, paper-b-swarm, paper-I-individual, paper-II-swarm, neighbour-inputs, weights-bounded,
continuous-pg-weights); the others from the compiled learner, when the feature they pin was
added (tests/golden.py says how to write them). Every change to the learner must reproduce them:
the same step count in every episode, the same arrivals, the same rule tables and random-stream
states, and every weight and centre within 1e-9 relative.
"""

import json

import numpy as np
import pytest

from tests.golden import CASES, Case, path_of, rollout


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_rollout_matches_the_golden_outputs(case: Case) -> None:
    with np.load(path_of(case)) as data:
        golden = {k: data[k] for k in data.files}
    got = rollout(case)
    assert sorted(got) == sorted(golden)
    np.testing.assert_array_equal(got["episode_steps"], golden["episode_steps"])
    np.testing.assert_array_equal(got["arrivals"], golden["arrivals"])
    for key, want in golden.items():
        have = got[key]
        if key.endswith("/rng"):
            assert json.loads(str(have)) == json.loads(str(want)), key
        elif want.dtype.kind in "iu":
            np.testing.assert_array_equal(have, want, err_msg=key)
        else:
            np.testing.assert_allclose(have, want, rtol=1e-9, atol=0, err_msg=key)
