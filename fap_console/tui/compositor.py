"""A compositor that sends only the dirty cells of a line, not the line up to them.

textual 8.2.8's `ChopsUpdate.render_segments` (what reaches a real terminal; its
`__rich_console__` twin is not used) crops each widget's line from the widget's
left edge to the end of the dirty span (`strip.crop(0, x2 - x)`, a TODO in its
source). A read-back mark moving at the right end of a slider thus re-sends
the whole slider line. Over SSH at 9600-baud-era speeds that is most of the
console's traffic, so the main screen uses this compositor, which starts the
crop at the dirty span. Dialogs keep textual's own.
"""

from __future__ import annotations

from rich.console import Console
from rich.control import Control
from textual._compositor import ChopsUpdate, Compositor


class CroppedChopsUpdate(ChopsUpdate):
    """ChopsUpdate whose terminal output covers each dirty span and nothing left of it."""

    def render_segments(self, console: Console) -> str:
        sequences: list[str] = []
        append = sequences.append
        chops = self.chops
        chop_ends = self.chop_ends
        last_y = self.spans[-1][0]
        for y, x1, x2 in self.spans:
            line = chops[y]
            ends = chop_ends[y]
            for end, (x, strip) in zip(ends, line.items(), strict=False):
                if strip is None or x > x2 or end <= x1:
                    continue
                start = max(x, x1)
                stop = min(end, x2)
                if start == x and stop == end:
                    append(Control.move_to(x, y).segment.text)
                    append(strip.render(console))
                    continue
                append(Control.move_to(start, y).segment.text)
                append(strip.crop(start - x, stop - x).render(console))
            if y != last_y:
                append("\n")
        return "".join(sequences)


class CroppingCompositor(Compositor):
    """Compositor whose partial updates are CroppedChopsUpdate."""

    def render_partial_update(self) -> ChopsUpdate | None:
        update = super().render_partial_update()
        if update is None:
            return None
        return CroppedChopsUpdate(update.chops, update.spans, update.chop_ends)
