"""The planners: offline timing (toppra), online streaming (ruckig), path repair (CasADi).

Each planning library is imported by exactly one subpackage here; the rest of
rss_plan sees only rss_plan's own types.
"""
