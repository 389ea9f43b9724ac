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
