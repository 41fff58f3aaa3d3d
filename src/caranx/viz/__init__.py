"""Pictures of the fish: the parametric 3-D body, headless animations and the paper's Fig 13.

Nothing is imported eagerly; import the submodules:

- :mod:`caranx.viz.body3d`: the 3-D body from the design, posed, exported to glTF and STL;
- :mod:`caranx.viz.fig13`: drawing the body in Matplotlib and the Fig 13 sequence;
- :mod:`caranx.viz.animate`: top-view and 3-D animations written as MP4 and GIF.
"""
