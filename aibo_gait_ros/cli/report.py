"""aibo-gait report DIR: regenerate report.md and the plots of a learn results folder."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from aibo_gait_ros.core.errors import AiboGaitError, file_error, load_json, one_line


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('dir', type=Path, help='a results folder written by aibo-gait learn')


def check(folder: Path) -> None:
    """The files of a results folder that the report reads, each checked: history.csv (which
    makes it a results folder), learn.json, summary.json and best_gait.yaml where present. A
    one-line AiboGaitError naming the first file that does not fit."""
    from aibo_gait_ros.core.evolution.run_files import BEST_GAIT, HISTORY, read_history
    from aibo_gait_ros.core.schema import load_gait
    from aibo_gait_ros.learn.options import OPTIONS_FILE, from_saved
    if not (folder / HISTORY).is_file():
        raise file_error(AiboGaitError, folder, f'has no {HISTORY}: not a learn results folder')
    read_history(folder / HISTORY)
    if (folder / OPTIONS_FILE).exists():
        data = load_json(folder / OPTIONS_FILE, AiboGaitError, 'learn options file')
        try:
            from_saved(data, out_dir=str(folder))
        except (TypeError, ValueError) as exc:
            raise file_error(AiboGaitError, folder / OPTIONS_FILE, one_line(str(exc))) from None
    if (folder / 'summary.json').exists():
        if not isinstance(load_json(folder / 'summary.json', AiboGaitError, 'run summary'), dict):
            raise file_error(AiboGaitError, folder / 'summary.json', 'not a JSON object')
    if (folder / BEST_GAIT).exists():
        load_gait(folder / BEST_GAIT)


def run(args: argparse.Namespace) -> int:
    from aibo_gait_ros.learn.report import write_report
    try:
        check(args.dir)
    except AiboGaitError as exc:
        print(f'aibo-gait report: {exc}', file=sys.stderr)
        return 2
    print(write_report(args.dir))
    return 0
