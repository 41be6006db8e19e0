"""Settings shared by every test folder.

Shared helpers are in ``tests/_shared.py`` (paths, a subprocess's environment),
importable as ``_shared`` because pyproject.toml puts ``tests`` on the path;
folder-specific helpers are modules of that folder (``tests/control/harness.py``,
``tests/operator/cli_session.py``, ...). No test imports from a ``conftest``: each
folder's conftest holds fixtures only.
"""
