"""Plug-in files the plug-in tests write to disk, as a user would: a filter registered on import."""

import textwrap

#: bilinear pulled towards grey: ``weight`` x bilinear + (1 - weight) / 2 (numbers that differ
#: from bilinear's and move when ``weight`` is edited); format with name and weight.
GREYED = textwrap.dedent('''
    """A plug-in filter: bilinear, pulled towards grey by WEIGHT."""
    from aliasing.filters import FilterDescriptor, get_filter, register_filter

    WEIGHT = {weight}


    def sample(texture, uv, jacobian, *, options=None, diagnostics=None):
        return WEIGHT * get_filter("bilinear")(texture, uv, None) + (1.0 - WEIGHT) * 0.5


    register_filter(FilterDescriptor("{name}", sample, summary="bilinear pulled towards grey"), replace=True)
''')


def small_study(plugin: str, filters, compute=("rmse", "psnr")) -> str:
    """A study file naming the plug-in file ``plugin``: two scenarios (0 and 75 degrees) of a 24 px
    frame, the ``filters`` by name, ``compute``'s metrics, one repeat."""
    entries = "".join(f'[[filters]]\nname = "{f}"\n' for f in filters)
    metrics = ", ".join(f'"{m}"' for m in compute)
    return (f'plugins = ["{plugin}"]\n\n[axes]\ndistance = [4.0]\nobliquity = [0.0, 75.0]\ntexture_size = [64]\nchecks = [8]\n'
            f'resolution = [24]\n\n{entries}\n[metrics]\ncompute = [{metrics}]\nrepeats = 1\n')
