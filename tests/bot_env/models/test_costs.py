"""The stage costs' defaults and range checks, against the paper's rules written out here.

Found unpinned by mutation testing (docs/validation.md, "Mutation testing"): the equal-weight
default of ``cost.weights`` and the bounds of the hide factor's parameters.
"""

from __future__ import annotations

import numpy as np
import pytest

from bot_env.costs import CostConfig, HideFactor
from bot_env.validation import ConfigError


@pytest.mark.parametrize("n_targets", [1, 2, 3])
def test_weights_default_to_equal_weights(n_targets):
    """Without ``weights`` every target weighs 1/K: the cost is the mean of the K losses."""
    c = CostConfig.from_dict({"kind": "detection"}, n_targets)
    assert c.weights == pytest.approx([1.0 / n_targets] * n_targets)
    cw = np.array([60.0, 90.0, 120.0][:n_targets])
    expected = sum(cw) / n_targets  # alpha_k = 1/K
    assert float(c.stage_cost(cw, np.zeros(n_targets))) == pytest.approx(expected)


def test_detect_and_hide_weights_each_targets_hidden_loss():
    """``sum_k alpha_k C^W_k f(C^S_k)``, f written out from its three pieces (paper eq. 9)."""
    c = CostConfig.from_dict(
        {"kind": "detect_and_hide", "weights": [0.25, 0.75], "low_db": 70, "high_db": 170}, 2
    )

    def f(x):  # 1 below 70 dB, 0.1 above 170 dB, linear between
        return 1.0 if x < 70 else 0.1 if x >= 170 else 1.0 + (0.1 - 1.0) * (x - 70) / 100

    cw, cs = np.array([85.0, 95.0]), np.array([60.0, 120.0])
    expected = 0.25 * 85 * f(60) + 0.75 * 95 * f(120)
    assert float(c.stage_cost(cw, cs)) == pytest.approx(expected)
    # the hide factor is only used by detect_and_hide
    plain = CostConfig.from_dict({"kind": "detection", "weights": [0.25, 0.75]}, 2)
    assert float(plain.stage_cost(cw, cs)) == pytest.approx(0.25 * 85 + 0.75 * 95)
    assert plain.hide_parameters()[0] == 0.0 and c.hide_parameters()[0] == 1.0


@pytest.mark.parametrize("epsilon", [1e-9, 0.5, 1.0])
def test_hide_factor_accepts_epsilon_in_0_1(epsilon):
    assert HideFactor(epsilon=epsilon).epsilon == epsilon


@pytest.mark.parametrize("epsilon", [0.0, -0.1, 1.0 + 1e-9, 2.0])
def test_hide_factor_rejects_epsilon_outside_0_1(epsilon):
    with pytest.raises(ConfigError, match=r"^cost\.epsilon: got .*; allowed: .*> 0 and <= 1"):
        HideFactor(epsilon=epsilon)


def test_hide_factor_needs_high_above_low():
    assert HideFactor(low_db=80.0, high_db=80.0 + 1e-6).slope < 0
    for high in (80.0, 79.0):
        with pytest.raises(ConfigError, match=r"^cost\.high_db: got .*; allowed: .*> 80 \(dB\)"):
            HideFactor(low_db=80.0, high_db=high)
    with pytest.raises(ConfigError, match=r"^cost\.high_db"):
        CostConfig.from_dict({"kind": "detect_and_hide", "low_db": 90, "high_db": 90}, 1)


def test_hide_factor_slope_and_parameters():
    h = HideFactor(epsilon=0.2, low_db=60.0, high_db=140.0)
    assert h.slope == pytest.approx((0.2 - 1.0) / 80.0)
    np.testing.assert_allclose(h.parameters(), [1.0, 0.2, 60.0, (0.2 - 1.0) / 80.0])
    assert h.parameters(active=False)[0] == 0.0
    np.testing.assert_allclose(h(np.array([[50.0, 100.0, 150.0]])), [[1.0, 0.6, 0.2]])


def test_cost_config_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"^cost\.kind: got 'hide'"):
        CostConfig.from_dict({"kind": "hide"}, 1)
    with pytest.raises(ConfigError, match=r"^mission\.weights: got \[1\.0\]; allowed: a list of 2"):
        CostConfig.from_dict({"kind": "detection", "weights": [1.0]}, 2, field="mission")
    with pytest.raises(ConfigError, match=r"^cost\.weights\[1\]: got -0\.5"):
        CostConfig.from_dict({"kind": "detection", "weights": [1.5, -0.5]}, 2)
    with pytest.raises(ConfigError, match=r"^cost\.weights: got \[0\.5, 0\.6\] \(sum 1\.1\)"):
        CostConfig.from_dict({"kind": "detection", "weights": [0.5, 0.6]}, 2)
    with pytest.raises(ConfigError, match=r"^cost: \['epsilon'\] only apply to kind"):
        CostConfig.from_dict({"kind": "detection", "epsilon": 0.2}, 1)
    with pytest.raises(ConfigError, match=r"^cost\.low_db: got 'x'"):
        CostConfig.from_dict({"kind": "detect_and_hide", "low_db": "x"}, 1)
    # a sum within 1e-9 of 1 is accepted as it is
    c = CostConfig.from_dict({"kind": "detection", "weights": [0.3, 0.7 + 5e-10]}, 2)
    assert c.weights == (0.3, 0.7 + 5e-10)


def test_stage_cost_of_a_batch_of_rows():
    """Stage costs of (n, K) losses row by row (n > 1), and of a (2, 3, K) batch."""
    c = CostConfig.from_dict({"kind": "detect_and_hide", "weights": [0.5, 0.5]}, 2)
    f = c.hide
    cw = np.array([[80.0, 100.0], [90.0, 70.0], [120.0, 60.0]])
    cs = np.array([[70.0, 150.0], [200.0, 90.0], [100.0, 250.0]])
    expected = [0.5 * cw[i, 0] * f(cs[i, 0]) + 0.5 * cw[i, 1] * f(cs[i, 1]) for i in range(3)]
    np.testing.assert_allclose(c.stage_cost(cw, cs), expected, rtol=1e-12)
    batch = c.stage_cost(np.stack([cw[:2]] * 3), np.stack([cs[:2]] * 3))
    assert batch.shape == (3, 2)
    np.testing.assert_allclose(batch, [expected[:2]] * 3, rtol=1e-12)
    # a single cs broadcast against every row of cw
    np.testing.assert_allclose(
        c.stage_cost(cw, cs[0]), [0.5 * a * f(70.0) + 0.5 * b * f(150.0) for a, b in cw]
    )


def test_unknown_and_missing_cost_keys_name_the_field():
    with pytest.raises(ConfigError, match=r"^cost: unknown key"):
        CostConfig.from_dict({"kind": "detection", "alpha": [1.0]}, 1)
    with pytest.raises(ConfigError, match=r"^targets\.cost"):
        CostConfig.from_dict({"weights": [1.0]}, 1, field="targets.cost")
