"""The ``walking_engine`` node's core: the PWalk-style engine (:mod:`.walking`), gait tables
blended by request direction (:mod:`.gait_table`), and the learn graph's hand-off of gaits
(:mod:`.handoff`)."""
