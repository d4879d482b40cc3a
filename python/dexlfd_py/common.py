"""Helpers shared by dexlfd's embedded Python modules."""


def import_pybullet():
    """Imports pybullet with its start-up banner sent to stderr, so that stdout stays clean
    for machine-readable output (pybullet prints its build time from C on import)."""
    import os
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        import pybullet
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet
