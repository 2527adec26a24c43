"""The ``sensor_bridge`` node's core: its backend registry (:mod:`.backends`) and the pacing of
frames, switch edges and pause calls (:mod:`.pacing`)."""
