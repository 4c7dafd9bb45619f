"""The shared map layer: 1 cm cells in growable tiles, the writers that turn map updates into
cells, the 30 cm coarse view, spiral search, routes and file export.

Start with ``cells`` (the states and their order), then ``grid`` (``TiledMap``) and ``writers``
(``apply``); ``coarse``, ``search`` and ``route`` are the exploration helpers; ``io`` the files;
``plausible`` judges a received change (could a robot have made it?).
"""

from bt_nao.map.cells import Cell
from bt_nao.map.coarse import CoarseMap
from bt_nao.map.grid import TiledMap
from bt_nao.map.io import load_map_yaml, save_map_yaml, save_outputs, save_png
from bt_nao.map.route import Route, plan_route
from bt_nao.map.search import spiral_search
from bt_nao.map.writers import apply

__all__ = [
    "Cell",
    "CoarseMap",
    "Route",
    "TiledMap",
    "apply",
    "load_map_yaml",
    "plan_route",
    "save_map_yaml",
    "save_outputs",
    "save_png",
    "spiral_search",
]
