"""3-D views of a cloud: the interactive viewer (``thermogis view``) and the off-screen oblique
pictures of the reports. :mod:`.layers` builds what is shown (no renderer needed), :mod:`.render`
draws it with pyvista (the optional extra ``view``), :mod:`.pictures` makes the reports' set.
"""

from .layers import COLOURS, Scene, ViewCloud, build_scene, read_view_cloud

__all__ = ["COLOURS", "Scene", "ViewCloud", "build_scene", "read_view_cloud"]
