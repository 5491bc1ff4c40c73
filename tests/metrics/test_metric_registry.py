"""The metric registry (mhhi.metrics.registry) and its reductions (mhhi.metrics.reductions):
every entry well-formed, the registry complete, bad entries refused, and hand-computed answers
for the registry-driven reductions, pooling and breakdowns."""
import math

import numpy as np
import pytest

from mhhi.metrics.joints import mpjpe
from mhhi.metrics.reductions import REDUCTIONS, breakdown, reduce
from mhhi.metrics.registry import (DIRECTIONS, GROUPS, INPUTS, METRICS, TABLE_NAMES, UNITS, Breakdown, Metric, build_registry,
                                   metric_info)

#: What the suite scores: the paper's marker error and its statistics (sec. 6), joint errors,
#: segmentation quality, and the pair metrics.
EXPECTED = [
    "marker_mean_mm", "marker_std_mm", "marker_median_mm", "marker_p90_mm", "marker_max_mm", "marker_frame_max_mm",
    "mpjpe_mm", "pa_mpjpe_mm", "pck50", "pck100", "pck150", "pcp",
    "surface_mean_mm", "surface_p90_mm", "surface_part_mean_mm", "silhouette_iou",
    "marker_mean_mm@contact", "mpjpe_mm@contact", "pa_mpjpe_mm@contact", "surface_mean_mm@contact",
    "iou", "iou_fg", "boundary_f", "iou_band", "iou_contact",
    "idf1", "hota_assa", "identity_swaps",
    "contact_precision", "contact_recall", "contact_f1", "contact_distance_mm", "gt_contact_frames",
    "pair_pa_mpjpe_mm", "root_vector_error_mm", "depth_order_accuracy",
    "penetration_mean_mm", "gt_penetration_mean_mm", "penetration_max_mm", "gt_penetration_max_mm",
    "seconds_per_frame",
]


def test_registry_holds_every_metric_of_the_suite_in_table_order():
    assert list(METRICS) == EXPECTED
    assert all(METRICS[n].name == n for n in METRICS)


@pytest.mark.parametrize("name", EXPECTED)
def test_each_entry_is_well_formed(name):
    m = METRICS[name]
    assert m.unit in UNITS and m.direction in DIRECTIONS and m.reduction in REDUCTIONS
    assert m.inputs in INPUTS and callable(m.compute)
    assert m.doc.strip() and "\n" not in m.doc
    # fractions correct are better high; errors, counts and times better low
    assert m.higher_is_better == (m.unit == "fraction") == (m.direction == "higher")
    assert m.per_actor == (INPUTS[m.inputs].group != "pair")
    for b in m.breakdowns:
        assert b.table in TABLE_NAMES and b.table in INPUTS[m.inputs].tables
    assert metric_info(name) is m


def test_inputs_are_well_formed_and_each_is_read_by_some_metric():
    assert {i.group for i in INPUTS.values()} <= set(GROUPS)
    for name, i in INPUTS.items():
        assert i.name == name and i.doc
        assert (i.pool is not None) == i.per_actor
        assert all(t in TABLE_NAMES for t in i.tables) and i.tables.get("per_frame", 0) == 0
        assert any(m.inputs == name for m in METRICS.values()), name


def _entry(**kw):
    base = dict(name="x_mm", unit="mm", direction="lower", inputs="joints", compute=mpjpe, reduction="mean", doc="a metric")
    return Metric(**{**base, **kw})


def test_a_duplicate_name_or_a_bad_field_is_refused_naming_it():
    a = _entry()
    assert build_registry([a]) == {"x_mm": a}
    with pytest.raises(ValueError, match="'x_mm' is registered twice"):
        build_registry([a, _entry(doc="another")])
    for field, bad in (("unit", "cm"), ("direction", "up"), ("reduction", "mode"), ("inputs", "depth_maps")):
        with pytest.raises(ValueError, match=f"metric 'x_mm': {field} must be one of"):
            _entry(**{field: bad})
    with pytest.raises(ValueError, match="name must be an identifier"):
        _entry(name="x mm")
    with pytest.raises(ValueError, match="compute must be callable"):
        _entry(compute=None)
    with pytest.raises(ValueError, match="scale"):
        _entry(scale=0.0)
    with pytest.raises(ValueError, match="breakdowns"):  # joints have no per-marker axis
        _entry(breakdowns=(Breakdown("per_marker", "x"),))
    with pytest.raises(ValueError, match="unknown metric 'nope'"):
        metric_info("nope")
    with pytest.raises(ValueError, match="unknown reduction 'mode'"):
        reduce("mode", [1.0])


# (T, M) = (2, 3) samples, one missing: frame means 2 and 6
X = np.array([[1.0, 3.0, np.nan], [4.0, 6.0, 8.0]])


#: reductions of samples of a given shape (per-frame counts, ratios per threshold; test_interaction_metrics)
SHAPED = {"pooled_precision", "pooled_recall", "pooled_f1", "mean_of_pooled_ratios"}


def test_reductions_hand_computed():
    r = {name: reduce(name, X) for name in REDUCTIONS if name not in SHAPED}
    assert r["nanmean"] == pytest.approx(22 / 5)
    # deviations from 4.4: -3.4 -1.4 -0.4 1.6 3.6, squares sum to 29.2, population variance 5.84
    assert r["nanstd"] == pytest.approx(math.sqrt(5.84))
    assert r["nanmedian"] == 4.0
    assert r["nanp90"] == pytest.approx(7.2)  # sorted 1 3 4 6 8: position 0.9 * 4 = 3.6, 6 + 0.6 * 2
    assert r["nanmax"] == 8.0
    assert r["max_of_frame_means"] == 6.0
    assert all(math.isnan(r[k]) for k in ("mean", "sum", "median", "max"))  # the NaN propagates
    full = np.nan_to_num(X, nan=2.0)
    assert (reduce("mean", full), reduce("sum", full), reduce("median", full), reduce("max", full)) == (4.0, 24.0, 3.5, 8.0)
    assert all(isinstance(v, float) for v in r.values())


def test_nan_reductions_of_nothing_are_nan_and_infinite_samples_are_refused():
    for name in ("nanmean", "nanstd", "nanmedian", "nanp90", "nanmax", "max_of_frame_means"):
        assert math.isnan(reduce(name, np.full((2, 2), np.nan)))
        with pytest.raises(ValueError, match="infinite"):
            reduce(name, np.array([[1.0, np.inf]]))


def test_breakdown_is_the_nan_mean_at_each_frame_or_column():
    assert breakdown(X, 0) == [2.0, 6.0]
    assert breakdown(X, 1) == [2.5, 4.5, 8.0]
    assert math.isnan(breakdown(np.array([[np.nan, 1.0]]), 1)[0])


def test_marker_metrics_of_two_actors_and_their_pooled_pair_by_hand():
    """Marker errors in mm, (T, M): A [[1, 3], [5, 7]], B [[2, NaN], [9, 11]]. The pair's
    frame holds both actors' markers: [[1, 3, 2, NaN], [5, 7, 9, 11]]."""
    a = np.array([[1.0, 3.0], [5.0, 7.0]])
    b = np.array([[2.0, np.nan], [9.0, 11.0]])
    pair = INPUTS["markers"].pool([a, b])
    np.testing.assert_array_equal(pair, [[1, 3, 2, np.nan], [5, 7, 9, 11]])
    mean, frame_max = METRICS["marker_mean_mm"], METRICS["marker_frame_max_mm"]
    assert (mean.value(a), mean.value(b), mean.value(pair)) == (4.0, pytest.approx(22 / 3), pytest.approx(38 / 7))
    assert (frame_max.value(a), frame_max.value(b), frame_max.value(pair)) == (6.0, 10.0, 8.0)  # pair frames: 2, 8
    assert METRICS["marker_max_mm"].value(pair) == 11.0


def test_joint_metrics_reduce_in_metres_then_scale_to_mm_and_pool_frames():
    gt = np.zeros((2, 17, 3))
    est = gt.copy()
    est[0, :, 0] = 0.010            # every joint 10 mm off in frame 0, 20 mm in frame 1
    est[1, :, 1] = 0.020
    m = METRICS["mpjpe_mm"]
    s = m.samples(gt, est)
    np.testing.assert_allclose(s, [0.010, 0.020])
    assert m.value(s) == pytest.approx(15.0)
    assert [x * m.scale for x in breakdown(s, 0)] == pytest.approx([10.0, 20.0])
    p = METRICS["pck50"]
    assert p.value(p.samples(gt, est)) == 1.0
    # the pair: each actor's frames count as frames of their own
    other = METRICS["pck50"].samples(gt, est + [0.1, 0, 0])      # 100+ mm off: all wrong
    pooled = INPUTS["joints"].pool([p.samples(gt, est), other])
    assert pooled.shape == (4, 17) and p.value(pooled) == 0.5


def test_pair_level_metric_identity_swaps_counts_frames():
    gt = np.zeros((3, 2, 1, 3))
    gt[:, 1, 0, 0] = 1.0
    est = gt.copy()
    est[[0, 2]] = est[[0, 2]][:, ::-1]   # frames 0 and 2: the estimates exchanged
    m = METRICS["identity_swaps"]
    assert not m.per_actor and m.value(m.samples(gt, est)) == 2.0
