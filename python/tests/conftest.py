import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def need(module):
    """Imports an optional peer; under CI (CI set) its absence is a failure, not a skip."""
    try:
        return __import__(module)
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail("%s is not installed: .ci/run installs it" % module)
        pytest.skip("%s is not installed" % module)
