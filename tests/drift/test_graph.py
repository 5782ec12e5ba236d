"""The global solve over pairwise measurements: hand-computed cases."""

import numpy as np

from nanoctl.drift._graph import solve_graph


def _e(i, j, dy, w=1.0):
    return (i, j, np.array([dy, 0.0]), w)


def test_loop_error_shared_by_weights():
    # 0->1 = 1, 1->2 = 1 (weight 1 each), 0->2 = 2.3 (weight 2): the loop misses by 0.3 px.
    # Minimise (d1 - 1)^2 + (d2 - d1 - 1)^2 + 2 (d2 - 2.3)^2: d1 = 1.12, d2 = 2.24 (by hand: normal equations
    # 2 d1 - d2 = 0, -d1 + 3 d2 = 5.6)
    s = solve_graph(3, [_e(0, 1, 1.0), _e(1, 2, 1.0), _e(0, 2, 2.3, 2.0)])
    np.testing.assert_allclose(s.drift[:, 0], [0.0, 1.12, 2.24], atol=1e-12)
    assert not s.flagged.any() and s.origin == 0
    # frame 2's residuals: 0.12 (edge 1-2, weight 1) and 0.06 (edge 0-2, weight 2): sqrt((0.0144 + 0.0072) / 3)
    np.testing.assert_allclose(s.residual[2], np.sqrt(0.0072), atol=1e-12)


def test_one_against_one_is_flagged_majority_is_not():
    # frame 2 measured twice, 3 px apart (each edge 1 px off the solution): its measurements disagree -> no number
    s = solve_graph(3, [_e(0, 1, 1.0), _e(0, 2, 2.0), _e(1, 2, 4.0)])
    assert s.flagged[2] and np.isnan(s.drift[2, 0]) and s.drift[1, 0] == 1.0
    # three measurements of frame 3, one 5 px off and weakest: it is dropped, frame 3 keeps its number
    s = solve_graph(4, [_e(0, 1, 1.0, 4), _e(1, 2, 1.0, 4), _e(2, 3, 1.0, 4), _e(0, 3, 3.0, 4), _e(1, 3, 7.0, 1)])
    assert not s.flagged.any()
    np.testing.assert_allclose(s.drift[:, 0], [0, 1, 2, 3], atol=1e-12)


def test_unlinked_frames_have_no_number_and_largest_group_is_origin():
    s = solve_graph(6, [_e(0, 1, 1.0), _e(2, 3, 1.0), _e(3, 4, 1.0), _e(4, 5, 1.0)])
    assert s.origin == 2
    assert np.isnan(s.drift[:2]).all() and np.allclose(s.drift[2:, 0], [0, 1, 2, 3])
