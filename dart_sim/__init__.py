"""The DART simulation of a team of NAO humanoids in a room (see docs/simulation.md).

Start with ``rooms`` (``load_room``), ``world`` (``SimWorld``, ``SimConfig``) and ``body``
(``SimBody``, the ``bt_nao.bodies.base.Body`` of a simulated NAO); ``ground_truth`` scores maps;
``generator`` makes random rooms.
"""
