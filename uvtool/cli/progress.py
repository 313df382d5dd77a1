"""Progress on stderr for the CLI: a tqdm bar on a terminal, a plain line every
10 s (and when the stage changes) otherwise, nothing with ``--quiet``.

tqdm was chosen over rich: it is small, has no dependencies of its own, and a
bar is all uvtool draws.
"""

from __future__ import annotations

import sys
import time

import click

__all__ = ["StageProgress", "BatchProgress"]

PLAIN_EVERY = 10.0  # seconds between plain progress lines


class StageProgress:
    """The ``progress(stage, done, total)`` callback of a long library call (:mod:`uvtool.progress`)."""

    def __init__(self, command: str, quiet: bool = False):
        self.command, self.quiet = command, quiet
        self.tty = sys.stderr.isatty()
        self.stage, self.bar, self.last = None, None, 0.0

    def __call__(self, stage: str, done: int, total: int | None) -> None:
        if self.quiet:
            return
        now = time.perf_counter()
        if stage != self.stage:
            self.close()
            self.stage, self.last = stage, now
            if self.tty and total:
                from tqdm import tqdm

                self.bar = tqdm(total=total, desc=f"{self.command}: {stage}", file=sys.stderr, unit="face",
                                unit_scale=True, leave=False, dynamic_ncols=True)
            else:
                click.echo(f"{self.command}: {stage}", err=True)
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
        elif total and now - self.last >= PLAIN_EVERY:
            self.last = now
            click.echo(f"{self.command}: {stage} {done}/{total}", err=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class BatchProgress:
    """``progress(record, done, total)`` of a batch: assets done, rate, ETA and failures so far."""

    def __init__(self, quiet: bool = False):
        self.quiet, self.bar, self.not_ok, self.last, self.start = quiet, None, 0, 0.0, time.perf_counter()

    def __call__(self, rec: dict, done: int, total: int) -> None:
        if rec["status"] != "ok":
            self.not_ok += 1
        if self.quiet:
            return
        if sys.stderr.isatty():
            if self.bar is None:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="asset", file=sys.stderr, dynamic_ncols=True)
            self.bar.update(1)
            self.bar.set_postfix(not_ok=self.not_ok, refresh=False)
            return
        now = time.perf_counter()
        if now - self.last >= PLAIN_EVERY or done == total:
            self.last = now
            rate = done / (now - self.start) * 60 if now > self.start else 0.0
            eta = (total - done) / rate * 60 if rate > 0 else 0.0
            click.echo(f"batch: {done}/{total} done, {self.not_ok} not ok, {rate:.1f} assets/min, ETA {eta:.0f} s",
                       err=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
