
import pytest


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path_factory, monkeypatch):
    """Every test gets its own policy cache, so no test sees a user's trained policy."""
    monkeypatch.setenv("DMPTAMP_CACHE", str(tmp_path_factory.mktemp("cache")))
