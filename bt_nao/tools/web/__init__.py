"""The live dashboard: a web page showing a control agent's map, robots, trees and chat.

``serve_dashboard(agent, host, port)`` starts it; see ``server`` (routes), ``hub`` (state and
deltas), ``source`` (what it reads from the agent) and ``static/`` (the page).
"""

from bt_nao.tools.web.server import DashboardHandle, serve_dashboard

__all__ = ["DashboardHandle", "serve_dashboard"]
