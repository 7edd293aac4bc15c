"""The Mitsuba 3 reference harness: the same scenes, the same rays, checked pixel by pixel.

The only part of the project that imports ``mitsuba`` or ``drjit``, and only
when one of its functions runs (``import whitted.reference`` loads neither).

* :mod:`~whitted.reference.variant` chooses the variant (cuda, llvm with a
  libLLVM >= 16 it finds itself, else scalar) and registers the plugins;
* :mod:`~whitted.reference.plugins`: the ``whitted`` integrator (deterministic,
  breadth-first in the JIT variants), the ``phong`` BSDF and the
  ``whitted_checker`` texture;
* :mod:`~whitted.reference.geometry` and :mod:`~whitted.reference.convert`:
  the scene model as a Mitsuba scene;
* :mod:`~whitted.reference.evaluate`: Mitsuba's radiance for the project's rays;
* :mod:`~whitted.reference.compare`: same-ray and native comparisons, their
  figures and files;
* :mod:`~whitted.reference.export`: Mitsuba XML from a scene;
* :mod:`~whitted.reference.bench`: Mitsuba's time for the benchmark script;
* :mod:`~whitted.reference.commands`: ``whitted compare`` and ``whitted export``.
"""
