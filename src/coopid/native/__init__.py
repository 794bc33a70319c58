"""Compiling coopid's C++ kernels against the installed ``pin`` wheel, once per environment.

- :mod:`.toolchain`: the headers, libraries and definitions of the ``pin`` wheel, and the
  :class:`~.builder.Recipe` of a kernel source;
- :mod:`.builder`: the cache key, the file lock, the compilation and the loading.

The kernels themselves live with what they compute: the tuning's planar rollout kernel in
:mod:`coopid.tuning.native`, the closed loop of :func:`coopid.simulate` in
:mod:`coopid.engine`.
"""
