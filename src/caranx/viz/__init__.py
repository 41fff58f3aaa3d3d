"""Plots and pictures of the fish. Plot functions take ``ax=None`` or make a new figure, and
return it; none shows it.

Nothing is imported eagerly; import the submodules:

- :mod:`caranx.viz.body3d`: the 3-D body from the design, posed, exported to glTF and STL;
- :mod:`caranx.viz.fig13`: drawing the body in Matplotlib and the Fig 13 sequence;
- :mod:`caranx.viz.animate`: top-view and 3-D animations written as MP4 and GIF;
- :mod:`caranx.viz.gait_plots`: the paper's Fig 3 and the joint table over a period.
"""
