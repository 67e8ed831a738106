"""What the two seeded-mode scenes (Kelvin-Helmholtz, Rayleigh-Taylor) declare alike: their
metrics and the set-up checks of the 2D box and the mode's wavelength. Imported at
validation (no numpy); the measurements themselves are in :mod:`mode_growth`."""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene

#: the metrics of a growth scene (``compare`` and the studies tabulate them)
GROWTH_METRICS = (Metric("amplitude", "mode amplitude", "{:.4g}"),
                  Metric("rate", "growth rate", "{:.3f}", legend="sigma {:.2f}"),
                  Metric("rate_over_smooth", "rate / linear (smoothed)", "{:.3f}"))


class GrowthScene(ModuleScene):
    """A seeded mode in a 2D box periodic in x (and, when ``periodic_y``, in y)."""

    label = ""                  # the scene's name in the messages
    periodic_y = True
    metrics = GROWTH_METRICS

    def cross_check(self, cfg):
        out = []
        d, p = cfg.domain, cfg.scene
        if d.ndim != 2:
            out.append(("domain", "ndim", f"the {self.label} box is 2D: set ndim = 2"))
        if self.periodic_y and not all(d.periodic[:2]):
            out.append(("domain", "periodic", "the shear layer is in a periodic box: set "
                        "periodic = .true., .true."))
        if not self.periodic_y and (not d.periodic[0] or d.periodic[1]):
            out.append(("domain", "periodic", "periodic in x, walls in y: set periodic = "
                        ".true., .false."))
        width = d.box_hi[0] - d.box_lo[0]
        modes = width / p.wavelength
        if abs(modes - round(modes)) > 1e-9 or round(modes) < 1:
            out.append((self.name, "wavelength", f"{p.wavelength:g} does not divide the "
                        f"box width {width:g}"))
        return out + self.cross_check_more(cfg)

    def cross_check_more(self, cfg) -> list[tuple[str, str, str]]:
        """The scene's own checks beyond the box and the wavelength."""
        return []
