"""The learn application: ``aibo-gait learn`` and ``launch/learn.launch.py``.

:mod:`.options` defines every learn option once; :mod:`.graph` turns them into the node graph;
:mod:`.supervisor` runs its processes; :mod:`.monitor` observes it (ground truth, status);
:mod:`.run` is the learn loop; :mod:`.report` writes the results folder's report.
"""
