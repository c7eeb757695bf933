"""render.drive with a clock around each call of the ray protocol (ray_client.h), for the
benches that split the shade stage's time (bench_profile, bench_refine). No bpy import: a
bench's worker process may load another build of manyl_core first."""
from __future__ import annotations

import time


def timed_drive(parts: dict, drive, clock=time.perf_counter):
    """`drive` (render.drive) itself, its client and visibility function wrapped (same rays,
    same order): adds to parts["fill_rays"], ["submit"], ["visibility"], ["embree"] (the
    tracer's own seconds, where the visibility function is a tracer's method), ["drive"],
    ["batches"] and ["rays"]. `clock`: time.perf_counter (wall) or time.thread_time."""
    class Timed:
        def __init__(self, client):
            self.client = client

        def fill_rays(self, o, d, tm):
            t0 = clock()
            n = self.client.fill_rays(o, d, tm)
            parts["fill_rays"] += clock() - t0
            if n:
                parts["batches"] += 1
                parts["rays"] += n
            return n

        def submit(self, visible):
            t0 = clock()
            self.client.submit(visible)
            parts["submit"] += clock() - t0

    def timed(client, visibility, *rest):   # drive's stop and capacity, as given
        inside = getattr(visibility, "__self__", None)

        def visible(o, d, tm):
            t0 = clock()
            before = inside.seconds if inside is not None else 0.0
            out = visibility(o, d, tm)
            parts["visibility"] += clock() - t0
            parts["embree"] += (inside.seconds - before) if inside is not None else 0.0
            return out

        t_start = clock()
        try:
            return drive(Timed(client), visible, *rest)
        finally:
            parts["drive"] += clock() - t_start
    return timed


#: The keys timed_drive adds to.
TIMED_KEYS = ("fill_rays", "submit", "visibility", "embree", "drive", "batches", "rays")
