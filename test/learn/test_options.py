"""The learn options, defined once (learn.options.LearnOptions): the CLI's options and the
launch file's arguments are generated from it, with one name and one default each."""
from __future__ import annotations

import argparse
import dataclasses

import pytest

from aibo_gait_ros.core.fitness.config import fitness_odometry_for
from aibo_gait_ros.learn.options import (LearnOptions, add_arguments, from_arguments,
                                         from_launch, from_saved, launch_arguments)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p


def test_every_option_is_a_cli_flag_and_a_launch_argument_of_the_same_name():
    """A field f is --f-with-dashes on the command line and f in the launch file, with the
    field's default in both (only the CLI's own final/final_repeats and the launch file's
    resume are on one side)."""
    fields = {f.name: f.default for f in dataclasses.fields(LearnOptions)}
    args = vars(parser().parse_args([]))
    assert set(args) == set(fields) - {'resume'}
    assert all(args[k] == fields[k] for k in args)
    launch = launch_arguments()
    assert set(launch) == set(fields) - {'final', 'final_repeats'}
    for k, text in launch.items():
        assert text == (str(fields[k]).lower() if isinstance(fields[k], bool) else str(fields[k]))


def test_cli_and_launch_give_the_same_options():
    """The same choices through either front end give equal LearnOptions."""
    cli = from_arguments(parser().parse_args([
        '--robot', 'ers210', '--max-evaluations', '12', '--no-publish-ground-truth',
        '--field-protocol', '--clock-mode', 'realtime', '--population-size', '6',
        '--out-dir', '/tmp/x']))
    launch = from_launch({'robot': 'ers210', 'max_evaluations': '12',
                          'publish_ground_truth': 'false', 'field_protocol': 'true',
                          'clock_mode': 'realtime', 'population_size': '6', 'out_dir': '/tmp/x'})
    assert cli == launch
    assert cli.fitness_odometry == fitness_odometry_for('ers210') == 'swing'
    assert not cli.accelerated and not cli.publish_ground_truth and cli.field_protocol


def test_defaults_resolve_in_one_place():
    """'' fitness odometry is the robot's (fitness_odometry_for); '' out_dir a dated folder
    under results/."""
    opts = LearnOptions()
    assert opts.fitness_odometry == fitness_odometry_for('ers7') == 'swing_forearm'
    assert opts.out_dir.startswith('results/learn-')


@pytest.mark.parametrize('kw, text', [
    ({'robots': 0}, 'robots must be >= 1'),
    ({'population_size': 0}, 'population_size must be >= 1'),
    ({'seed': -1}, 'seed must be >= 0'),
    ({'final_repeats': 0}, 'final_repeats must be >= 1'),
    ({'robot': 'ers9'}, 'robot must be one of ers7, ers210'),
    ({'handoff_delay': -1.0}, 'handoff_delay must be in'),
])
def test_bad_options_are_refused_with_their_reason(kw, text):
    """Each refused value names the option and what it must be."""
    with pytest.raises(ValueError, match=text):
        LearnOptions(**kw)


def test_a_saved_options_file_with_an_unknown_key_is_refused():
    """learn.json from elsewhere: an unknown key is named, not a traceback."""
    saved = dataclasses.asdict(LearnOptions(out_dir='/tmp/r'))
    assert from_saved(saved) == LearnOptions(out_dir='/tmp/r')
    with pytest.raises(ValueError, match="unknown option 'evaluations'"):
        from_saved({**saved, 'evaluations': 3})


@pytest.mark.parametrize('robots, part', [
    (1, 'all'), (1, 'manager'), (1, 'robots'), (1, 'robot1'), (3, 'robot3'), (3, 'robots')])
def test_parts_a_machine_can_run(robots, part):
    """all, manager, robots and robot1..robotK (K up to --robots); only all and manager run
    the evolution manager and the learn loop."""
    opts = LearnOptions(robots=robots, part=part)
    assert opts.runs_manager == (part in ('all', 'manager'))


@pytest.mark.parametrize('kw, text', [
    ({'part': 'robot3', 'robots': 2},
     r"part must be all, manager, robots or robot1\.\.robot2 \(robots is 2\), got 'robot3'"),
    ({'part': 'robot2'}, r"part must be all, manager, robots or robot1 \(robots is 1\)"),
    ({'part': 'robot0', 'robots': 2}, "got 'robot0'"),
    ({'part': 'robot01', 'robots': 2}, "got 'robot01'"),
    ({'part': 'robot'}, "got 'robot'"),
    ({'part': 'managers'}, "got 'managers'"),
])
def test_a_part_that_is_not_in_the_graph_is_refused(kw, text):
    """A robot beyond --robots, or a name that is no part: one line naming the parts there are."""
    with pytest.raises(ValueError, match=text):
        LearnOptions(**kw)
