"""Studies: sweeps of viewing distance x obliquity (x rotation, sizes) over checker planes."""

from aliasing.study.spec import Study, load_study, parse_study

__all__ = ["Study", "load_study", "parse_study"]
