"""report.md and plots of a learn results folder (``aibo-gait report DIR`` regenerates them).

Plots (PNG, matplotlib's Agg backend):
- ``fitness.png``: fitness per evaluation with the best so far, and the ground-truth forward
  speed of each evaluation (ground_truth.csv) with the best so far;
- ``trajectories.png``: paws and knees of the best gait, commanded (dotted) and measured
  (solid) in the body frame seen from the side, the ground-contact part in grey — the
  paper's Figure 4;
- ``odometry.png``: the proprioceptive odometry path against ground truth and forward
  odometry, for the best gait walked on the simulator.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from aibo_gait_ros.core.evolution.run_files import read_history, told
from aibo_gait_ros.core.robot.config import FRAME_DT, LEGS

PAPER = ('ERS-210 forward 311 ± 3 mm/s after about 3 h; ERS-7 forward 400 mm/s at 2.3 steps/s, '
         'backward 294 mm/s at 1.9 steps/s; ball following 331 mm/s forward, 195°/s rotation '
         'at 3.1 steps/s (Röfer 2004).')


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_fitness(out: Path, rows, truth) -> Path:
    plt = _plt()
    done = told(rows)
    f = np.array([float(r['fitness'] or 'nan') for r in done])
    n = np.arange(1, len(f) + 1)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a1.plot(n, f, '.', label='fitness (eq. 15)')
    if len(f):
        a1.plot(n, np.fmax.accumulate(np.nan_to_num(f, nan=0.0)), '-', label='best so far')
    a1.set_ylabel('fitness')
    a1.legend(loc='lower right')
    a1.grid(alpha=0.3)
    v = np.array([truth.get(r['gait_id'], {}).get('x', math.nan) for r in done])
    a2.plot(n, v, '.', color='tab:green', label='ground-truth forward speed')
    if len(v) and np.isfinite(v).any():
        a2.plot(n, np.fmax.accumulate(np.nan_to_num(v, nan=-np.inf)), '-', color='tab:green',
                alpha=0.6, label='fastest so far')
    odo = np.array([float(r['measured_x']) for r in done])
    a2.plot(n, odo, 'x', color='tab:orange', ms=4, label='odometry (what learning sees)')
    a2.set_xlabel('evaluation')
    a2.set_ylabel('m/s')
    a2.legend(loc='lower right')
    a2.grid(alpha=0.3)
    return _save(fig, out / 'fitness.png')


def plot_trajectories(out: Path, tr) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    k0 = max(0, len(tr.t) - int(2 * 0.55 / FRAME_DT))    # the last two steps or so
    for ax, legs, title in ((axes[0], ('lh',), 'hind leg (lh)'), (axes[1], ('lf',), 'front leg (lf)')):
        for leg in legs:
            i = LEGS.index(leg)
            for pts_c, pts_m, name in ((tr.paw_cmd, tr.paw_meas, 'paw'),
                                       (tr.knee_cmd, tr.knee_meas, 'knee')):
                c = pts_c[k0:, i]
                m = pts_m[k0:, i]
                ax.plot(c[:, 0] * 1e3, c[:, 2] * 1e3, ':', lw=1.2, label=f'{name} commanded')
                ax.plot(m[:, 0] * 1e3, m[:, 2] * 1e3, '-', lw=1.0, label=f'{name} measured')
                g = tr.contact[k0:, i]
                gx = np.where(g, m[:, 0], np.nan) * 1e3
                gz = np.where(g, m[:, 2], np.nan) * 1e3
                ax.plot(gx, gz, '-', color='0.45', lw=5, alpha=0.45, zorder=3,
                        label=f'{name} measured, leg on the ground' if name == 'paw' else None)
        ax.set_title(title)
        ax.set_xlabel('x forward (mm, body frame)')
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('z up (mm, body frame)')
    axes[1].legend(fontsize=7, loc='best')
    fig.suptitle('Best gait: feet and knees, commanded vs measured (cf. Röfer 2004, Fig. 4)')
    return _save(fig, out / 'trajectories.png')


def plot_odometry(out: Path, tr) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(tr.truth_pose[:, 0], tr.truth_pose[:, 1], '-', label='ground truth')
    if len(tr.odom_pose):
        ax.plot(tr.odom_pose[:, 0], tr.odom_pose[:, 1], 'o-', ms=3, label='proprioceptive odometry')
        ax.plot(tr.forward_pose[:, 0], tr.forward_pose[:, 1], 's--', ms=3,
                label='forward odometry (executed requests)')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title('Best gait: odometry path against ground truth')
    return _save(fig, out / 'odometry.png')


def write_report(out: Path) -> Path:
    """(Re)write report.md and the three plots of results folder ``out``."""
    from aibo_gait_ros.core.schema import load_gait
    from aibo_gait_ros.core.trial.trace import trace_gait
    from aibo_gait_ros.learn.truth import read_truth
    out = Path(out)
    opts = json.loads((out / 'learn.json').read_text()) if (out / 'learn.json').is_file() else {}
    summary = json.loads((out / 'summary.json').read_text()) if (out / 'summary.json').is_file() else {}
    rows = read_history(out / 'history.csv')
    truth = read_truth(out / 'ground_truth.csv')
    plots = [plot_fitness(out, rows, truth)]
    robot = opts.get('robot', 'ers7')
    best_path = out / 'best_gait.yaml'
    if best_path.is_file():
        request = tuple((summary.get('final') or {}).get('request') or (0.6, 0.0, 0.0))
        tr = trace_gait(robot, load_gait(best_path), seconds=8.0, request=request, seed=1)
        plots += [plot_trajectories(out, tr), plot_odometry(out, tr)]
    done = told(rows)
    lines = ['# aibo-gait learn: results', '']
    if opts:
        lines += [f'- robot `{robot}`, scenario `{opts.get("scenario")}`, optimizer '
                  f'`{opts.get("optimizer")}`, {opts.get("robots", 1)} robot(s), seed '
                  f'{opts.get("seed")}, {"real-time" if opts.get("realtime") else "accelerated"} clock']
    lines += [f'- evaluations: {len(done)} (attempts incl. re-queued: {len(rows)})']
    if summary.get('wall_seconds'):
        lines += [f'- wall time of the learning graph: {summary["wall_seconds"]:.0f} s']
    if done:
        best = max(done, key=lambda r: float(r['fitness'] or 0.0))
        lines += [f'- best individual: `{best["gait_id"]}`, fitness {float(best["fitness"]):.4g}, '
                  f'odometry speed {float(best["measured_x"]):.3f} m/s'
                  + (f', ground truth {truth[best["gait_id"]]["x"]:.3f} m/s'
                     if best['gait_id'] in truth else '')]
    fin = summary.get('final') or {}
    if 'best' in fin:
        lines += ['', '## Re-evaluated on fresh seeds (10 s each, ground truth, no ROS)', '',
                  '| gait | forward speed per seed (m/s) | mean | fell |', '|---|---|---|---|']
        for name in ('start', 'best'):
            g = fin[name]
            lines.append(f'| {name} (`{g["gait_id"]}`) | '
                         + ', '.join(f'{v:.3f}' for v in g['speed_x'])
                         + f' | {g["mean_speed_x"]:.3f} | {sum(g["fell"])} of {len(g["fell"])} |')
        lines += ['', f'Speed-up best / start: **{fin["speedup"]:.2f}×** (seeds {fin["seeds"]}).']
    lines += ['', '## The paper, for comparison', '', PAPER, '', '## Plots', '']
    for p in plots:
        lines.append(f'![{p.stem}]({p.name})')
    lines += ['', 'Files: history.csv (every attempt, every gene), ground_truth.csv (evaluation '
              'only), checkpoint.json, best_gait.yaml (loadable by walking_engine as '
              '`gait_file`), params/ (the parameter file of every node), logs/.', '']
    p = out / 'report.md'
    p.write_text('\n'.join(lines))
    return p
