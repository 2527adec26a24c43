"""aibo-gait report DIR: regenerate report.md and the plots of a learn results folder."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('dir', type=Path, help='a results folder written by aibo-gait learn')


def run(args: argparse.Namespace) -> int:
    from aibo_gait_ros.learn.report import write_report
    if not (args.dir / 'history.csv').is_file():
        print(f'aibo-gait report: {args.dir} has no history.csv: not a learn results folder',
              file=sys.stderr)
        return 2
    print(write_report(args.dir))
    return 0
