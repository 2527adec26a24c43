"""Benchmark: proprioceptive odometry against the simulator's ground truth.

For each run (robot, gait, request, carpet friction) the robot walks ``seconds`` on the
simulator (field protocol off); the steps after the first ``skip`` s are integrated by four
odometries — ``exact`` (the exact variant, what ``odom`` publishes, forward fallback on
invalid steps), ``paper`` (eqs. 1 + 6–8), ``swing`` (eqs. 12 + 6–8) and ``forward`` (the
executed request) — and, not the paper's, ``exact_forearm`` (the exact variant's x and y
averaged with the front legs' cowling measurement, core.odometry.step_speeds) and ``rigid``
(the rigid-body fit over the hind stance paws and the forearm contacts together,
``StepResult.measured_rigid``) — and compared with the true trunk pose over the same interval:

* ``distance_error_pct``: |final position error| / true path length × 100;
* ``heading_error_deg_per_m``: |final yaw error| / true path length (deg/m);
* ``heading_error_pct``: |yaw error| / |true yaw change| × 100 (turning runs).

Every run is walked on three seeds (fresh trials: sensor noise and a perturbed start pose);
the errors are their mean, with the worst seed and each seed's value in the JSON.

Calibrated variants (``calibrate=True``, the default): for every (robot, gait) of RUNS a
calibration (core.odometry.calibration: per-axis gains, weighted least squares against the
truth) is fitted on walks with seeds 101–103 — never an evaluated seed — and
applied to the evaluated runs: ``exact_cal`` (the exact variant's gains), ``exact_blend``
(the same gains, odom's ``heading_source: blend``: the executed turn rate plus the feet's
low-passed disagreement with it) and, so the comparison stays fair, ``forward_cal`` (the
executed request with gains fitted the same way), and ``rigid_cal`` (the rigid fit with gains
and the cross terms of OdometryConfig.cross: y from x, x from y, θ from y), ``exact_table`` and
``rigid_table`` (gains, cross terms and the slip table of OdometryConfig.slip_table: each
calibration walk's remaining error, added near its executed request), and ``rigid_walks``:
the same fitted as a team calibrates a real robot, from each walk's end pose alone
(core.odometry.calibration.calibrate_from_walks, no per-step truth). The slippery runs use
the normal carpet's calibration (a team calibrates on its carpet, then the carpet changes).

Goals: ≤ 5 % straight, ≤ 10 % sideways, heading < 10 % turning, and better than
forward odometry on the slippery carpet. Each run states them twice: ``goal_met`` for the
uncalibrated exact variant (what ``odom`` publishes without a calibration file) and
``goal_met_calibrated`` for :data:`CALIBRATED_DEFAULT`, what ``odom`` publishes with the file
``aibo-gait calibrate-odometry`` writes by default.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from aibo_gait_ros.core.odometry.calibration import (
    OdometryCalibration,
    fit_calibration,
    merge_samples,
)
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.pose import advance, calibrated_twist, relative_pose
from aibo_gait_ros.core.odometry.steps import step_speeds
from aibo_gait_ros.core.odometry.walks import calibrate_from_walks
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot.config import load_robot
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.core.trial.calibration import calibration_walks, step_samples, trial_walk
from aibo_gait_ros.core.trial.walk import Trial, run_trial, slippery

VARIANTS = ('exact', 'paper', 'swing', 'forward', 'exact_forearm', 'rigid')
CALIBRATED = ('exact_cal', 'exact_blend', 'forward_cal', 'rigid_cal', 'exact_table',
              'rigid_table', 'rigid_walks')
#: the calibrated variant that ``aibo-gait calibrate-odometry``'s defaults produce (odom_source
#: rigid, cross terms, slip table): the odometry a team localizes with
CALIBRATED_DEFAULT = 'rigid_table'

#: (name, robot, gait file stem, request (m/s, m/s, rad/s), sliding friction or None, kind)
RUNS = (
    ('ers210_table1_forward', 'ers210', 'ers210_table1_initial', (0.45, 0.0, 0.0), None,
     'straight'),
    ('ers210_table1_best_forward', 'ers210', 'ers210_table1_best', (0.45, 0.0, 0.0), None,
     'straight'),
    ('ers7_forward', 'ers7', 'ers7_initial', (0.6, 0.0, 0.0), None, 'straight'),
    ('ers7_sideways', 'ers7', 'ers7_initial', (0.0, 0.3, 0.0), None, 'sideways'),
    ('ers7_turning', 'ers7', 'ers7_initial', (0.0, 0.0, 2.0), None, 'turning'),
    ('ers7_forward_turning', 'ers7', 'ers7_initial', (0.3, 0.0, 1.0), None, 'turning'),
    # not one of the calibration walks' motions (core.odometry.calibration.MOTIONS): how a
    # slip table fitted on those carries over to a motion between them
    ('ers7_curve_off_table', 'ers7', 'ers7_initial', (0.45, 0.1, -0.5), None, 'turning'),
    ('ers7_forward_slippery_0.25', 'ers7', 'ers7_initial', (0.6, 0.0, 0.0), 0.25, 'straight'),
    ('ers7_forward_slippery_0.1', 'ers7', 'ers7_initial', (0.6, 0.0, 0.0), 0.1, 'straight'),
)

GOALS = {'straight': 5.0, 'sideways': 10.0, 'turning': 10.0}


def calibrations(robot: str, gait_stem: str, seeds: tuple[int, ...], seconds: float = 8.0,
                 skip: float = 1.0, pose_jitter: float = 0.0
                 ) -> dict[str, OdometryCalibration]:
    """The calibrations of CALIBRATED for one gait, fitted on walks with ``seeds``."""
    gait = load_gait(config_dir() / 'gaits' / f'{gait_stem}.yaml')
    trials = calibration_walks(robot, gait, seeds=seeds, seconds=seconds,
                               pose_jitter=pose_jitter)
    samples = merge_samples(step_samples(t, odom_source='exact', skip=skip) for t in trials)
    truth = f'simulator ground truth, seeds {" ".join(map(str, seeds))}'
    fwd = dict(samples, measured=samples['executed'])
    rigid = merge_samples(step_samples(t, odom_source='rigid', skip=skip) for t in trials)
    return {
        'exact_cal': fit_calibration(samples, robot=robot, gait=gait_stem, truth=truth,
                                     odom_source='exact'),
        'exact_blend': fit_calibration(samples, robot=robot, gait=gait_stem, truth=truth,
                                       odom_source='exact', heading_source='blend'),
        'forward_cal': fit_calibration(fwd, robot=robot, gait=gait_stem, truth=truth,
                                       odom_source='exact'),
        'rigid_cal': fit_calibration(rigid, robot=robot, gait=gait_stem, truth=truth,
                                     odom_source='rigid', cross=True),
        'exact_table': fit_calibration(samples, robot=robot, gait=gait_stem, truth=truth,
                                       odom_source='exact', cross=True, table=True),
        'rigid_table': fit_calibration(rigid, robot=robot, gait=gait_stem, truth=truth,
                                       odom_source='rigid', cross=True, table=True),
        'rigid_walks': calibrate_from_walks(
            [trial_walk(t, skip=skip, name=str(k)) for k, t in enumerate(trials)],
            robot=robot, gait=gait_stem, odom_source='rigid', cross=True, table=True,
            truth=f'the end pose of each walk (seeds {" ".join(map(str, seeds))})'),
    }


def _twist_of(variant: str, step: Any, cals: dict[str, OdometryCalibration],
              bias: float) -> tuple[np.ndarray, float]:
    if variant in cals:
        cfg = cals[variant].apply(OdometryConfig())
        m = step.executed if variant == 'forward_cal' else step_speeds(step, cfg.odom_source)
        return calibrated_twist(cfg, m, step.executed, bias)
    if variant == 'forward':
        return step.executed, bias
    return step_speeds(step, variant), bias


def evaluate_trial(trial: Trial, skip: float = 1.0,
                   cals: dict[str, OdometryCalibration] | None = None) -> dict[str, Any]:
    """Integrate each odometry over the steps after ``skip`` s; errors against ground truth.
    ``cals``: calibrated variants to add (name → calibration, see :func:`calibrations`)."""
    cals = cals or {}
    steps = [s for s in trial.steps if s.start >= skip - 1e-9]
    if not steps:
        return {'steps': 0}
    i0, i1 = trial.frame_at(steps[0].start), trial.frame_at(steps[-1].end)
    truth = trial.truth_pose[i0:i1 + 1]
    rel = np.array([relative_pose(truth[0], p) for p in truth])
    path = float(np.sum(np.linalg.norm(np.diff(rel[:, :2], axis=0), axis=1)))
    turned = float(np.sum(np.abs(np.diff(np.unwrap(truth[:, 2])))))
    final = rel[-1]
    out: dict[str, Any] = {
        'steps': len(steps), 'invalid_steps': sum(not s.valid for s in steps),
        'seconds': float(steps[-1].end - steps[0].start),
        'true_path_m': path, 'true_turn_deg': math.degrees(turned),
        'true_final': [float(v) for v in final],
        'true_speed': [float(v) for v in (final / max(steps[-1].end - steps[0].start, 1e-9))],
        'mean_paw_slip_mps': [float(v) for v in trial.mean_slip[2:]],
    }
    for v in VARIANTS + tuple(cals):
        pose, bias = np.zeros(3), 0.0
        for s in steps:
            tw, new_bias = _twist_of(v, s, cals, bias)
            if s.valid and np.all(np.isfinite(tw)):
                bias = new_bias
            else:
                tw = s.executed if np.all(np.isfinite(s.executed)) else np.zeros(3)
            pose, _ = advance(pose, tw, s.duration)
        err = pose - final
        err[2] = math.remainder(err[2], 2 * math.pi)
        out[v] = {
            'final': [float(x) for x in pose],
            'distance_error_pct': float(100.0 * np.hypot(err[0], err[1]) / max(path, 1e-6)),
            'heading_error_deg_per_m': float(math.degrees(abs(err[2])) / max(path, 1e-6)),
            'heading_error_pct': float(100.0 * abs(err[2]) / turned) if turned > 0.5 else None,
        }
    return out


def run_one(robot: str, gait_stem: str, request: tuple[float, float, float],
            friction: float | None = None, *, seconds: float = 8.0, seed: int = 0,
            skip: float = 1.0, cals: dict[str, OdometryCalibration] | None = None,
            pose_jitter: float = 0.0) -> dict[str, Any]:
    """One run: simulate and compare (field protocol off, sensor noise on)."""
    from aibo_gait_ros.core.sim.aibo_sim import SimOptions
    from aibo_gait_ros.core.sim.field import FieldOptions
    cfg = load_robot(robot)
    if friction is not None:
        cfg = slippery(cfg, friction)
    gait = load_gait(config_dir() / 'gaits' / f'{gait_stem}.yaml')
    trial = run_trial(cfg, gait, seconds=seconds, request=request, seed=seed,
                      sim_options=SimOptions(field=FieldOptions(enabled=False)),
                      fitness_odometry=(), until_reported=0.0, pose_jitter=pose_jitter)
    out = evaluate_trial(trial, skip, cals)
    out.update(robot=robot, gait=gait_stem, request=list(request),
               friction=cfg.contact.friction[0], fell=bool(trial.fallen.any()))
    return out


def _mean_over_seeds(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """One run's result over several seeds: each variant's errors as the mean, with the
    worst seed (``*_max``) and every seed's value (``per_seed``)."""
    out = dict(per_seed[0])
    for v in VARIANTS + CALIBRATED:
        if v not in out:
            continue
        agg: dict[str, Any] = {}
        for key in ('distance_error_pct', 'heading_error_deg_per_m', 'heading_error_pct'):
            vals = [r[v][key] for r in per_seed if r[v].get(key) is not None]
            agg[key] = float(np.mean(vals)) if vals else None
            agg[f'{key}_max'] = float(np.max(vals)) if vals else None
            agg[f'{key}_per_seed'] = vals
        out[v] = agg
    out['fell'] = any(r.get('fell') for r in per_seed)
    return out


def run(seconds: float = 8.0, seeds: tuple[int, ...] | list[int] = (0, 4, 8),
        skip: float = 1.0, calibrate: bool = True, pose_jitter: float = 0.03
        ) -> dict[str, Any]:
    """All RUNS on every seed of ``seeds`` (fresh trials: sensor noise and a start pose
    perturbed by ±``pose_jitter`` rad per joint); the JSON of ``aibo-gait bench odometry``.
    Calibrations are fitted on seeds 101–103, none of the evaluated ones."""
    runs: dict[str, Any] = {}
    fitted: dict[tuple[str, str], dict[str, OdometryCalibration]] = {}
    train = (101, 102, 103)
    for name, robot, gait, req, friction, kind in RUNS:
        if calibrate and (robot, gait) not in fitted:
            fitted[(robot, gait)] = calibrations(robot, gait, train, seconds, skip,
                                                 pose_jitter=pose_jitter)
        cals = fitted.get((robot, gait), {})
        r = _mean_over_seeds([run_one(robot, gait, req, friction, seconds=seconds, seed=sd,
                                      skip=skip, cals=cals, pose_jitter=pose_jitter)
                              for sd in seeds])
        r['calibration'] = {k: {'scale': list(c.scale),
                                'cross': list(c.cross),
                                'slip_table': [list(e) for e in c.slip_table],
                                'executed_turn_gain': c.executed_turn_gain,
                                'heading_source': c.heading_source,
                                'twist_std': [math.sqrt(v) for v in c.twist_variance],
                                'steps': c.steps, 'truth': c.truth} for k, c in cals.items()}
        r['kind'] = kind
        metric_key = 'heading_error_pct' if kind == 'turning' else 'distance_error_pct'
        r['goal_pct'] = GOALS[kind]
        r['goal_metric'] = metric_key + ' (mean over seeds)'
        for v in ('exact', 'rigid') + CALIBRATED:
            if v in r:
                m = r[v].get(metric_key)
                r[v]['goal_met'] = bool(m is not None and m <= GOALS[kind])
                worst = r[v].get(metric_key + '_max')
                r[v]['goal_met_every_seed'] = bool(worst is not None and worst <= GOALS[kind])
                if friction is not None:
                    ex = r[v].get('distance_error_pct')
                    fw = r['forward'].get('distance_error_pct')
                    r[v]['better_than_forward'] = bool(ex is not None and fw is not None
                                                       and ex < fw)
        r['goal_met'] = r['exact']['goal_met']
        if CALIBRATED_DEFAULT in r:
            cal = r[CALIBRATED_DEFAULT]
            r['goal_met_calibrated'] = cal['goal_met'] and cal.get('better_than_forward', True)
        if friction is not None:
            r['better_than_forward'] = r['exact']['better_than_forward']
        runs[name] = r
    return {'benchmark': 'odometry', 'seconds': seconds, 'seeds': list(seeds), 'skip': skip,
            'pose_jitter': pose_jitter, 'calibration_seeds': list(train) if calibrate else [],
            'runs': runs}


def summary(result: dict[str, Any]) -> str:
    names = list(VARIANTS) + [v for v in CALIBRATED
                              if any(v in r for r in result['runs'].values())]
    lines = [f'{"run":28s} {"kind":9s} ' + ' '.join(f'{v:>17s}' for v in names),
             f'{"":28s} {"":9s} ' + ' '.join(f'{"dist% hdg°/m":>17s}' for _ in names)]
    for name, r in result['runs'].items():
        cells = []
        for v in names:
            e = r.get(v, {})
            h = e.get('heading_error_pct')
            cells.append(f'{e.get("distance_error_pct", math.nan):7.1f} '
                         f'{e.get("heading_error_deg_per_m", math.nan):5.1f}'
                         + (f'({h:3.0f}%)' if h is not None else '      '))
        lines.append(f'{name:28s} {r["kind"]:9s} ' + ' '.join(f'{c:>17s}' for c in cells)
                     + f'  goal: exact {"met" if r["goal_met"] else "MISSED"}'
                     + (f', calibrated {"met" if r["goal_met_calibrated"] else "MISSED"}'
                        if 'goal_met_calibrated' in r else '')
                     + ''.join(f' ({v} {"met" if r[v]["goal_met"] else "MISSED"})'
                               for v in ('exact_cal', 'exact_blend', 'rigid_cal')
                               if v in r))
    lines.append(f'mean over seeds {result["seeds"]}'
                 + (f'; calibrated variants fitted on seeds {result["calibration_seeds"]}'
                    if result.get('calibration_seeds') else ''))
    return '\n'.join(lines)
