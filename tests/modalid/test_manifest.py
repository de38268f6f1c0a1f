"""Campaign manifest parsing and its errors."""

import pytest

from modalid.errors import ManifestError
from modalid.manifest import read_manifest

GOOD = """
[campaign]
name = "pods"
[defaults]
force = "force"
response = "acc"
band = [2000, 3000]
df = 2
[[test]]
id = "closed"
record = "a.uff"
pod_length_mm = 760.2
[[test]]
id = "open"
record = "b.uff"
pod_length = 0.9689
band = [1900.0, 2900.0]
"""


def test_manifest_defaults_and_overrides(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(GOOD)
    manifest = read_manifest(path)
    assert manifest.name == "pods"
    closed, opened = manifest.tests
    assert closed.pod_length == pytest.approx(0.7602)
    assert closed.band == (2000.0, 3000.0)
    assert opened.band == (1900.0, 2900.0)
    assert closed.settings["df"] == 2.0
    assert closed.record == (tmp_path / "a.uff").resolve()


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace('band = [2000, 3000]', 'band = [3000, 2000]'), "band must be"),
        (lambda t: t.replace('id = "open"', 'id = "closed"'), "'closed': id used twice"),
        (lambda t: t.replace("[campaign]", "[campaign"), "not a valid TOML"),
        (lambda t: t.replace("df = 2", "df = 'two'"), r"\[defaults\]: df must be a number"),
    ],
)
def test_manifest_errors_name_the_test(tmp_path, edit, match):
    path = tmp_path / "m.toml"
    path.write_text(edit(GOOD))
    with pytest.raises(ManifestError, match=match):
        read_manifest(path)


def test_missing_manifest(tmp_path):
    with pytest.raises(ManifestError, match="not found"):
        read_manifest(tmp_path / "none.toml")
