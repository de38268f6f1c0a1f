"""Property tests: a campaign manifest with a wrong value is refused, naming the file and key.

A valid manifest gets one key of ``[defaults]``, of a ``[[test]]`` or of ``[campaign]`` set to
a value of the wrong type or out of its range (``overlap = 1.5``, ``window = "furlong"``,
``pod_length_mm = "abc"``, ``band = [3000.0, 2000.0]``), or a table misspelt. A wrong value of
``[campaign]`` / ``[defaults]`` or a malformed table must raise
:class:`~modalid.errors.ManifestError` whose message names the manifest file and the key; a
wrong value in one ``[[test]]`` fails that test only (:attr:`modalid.manifest.TestSpec.error`,
naming the file and the key), as :mod:`modalid.manifest` documents, so the others still run.
The settings' ranges are those the estimators and fits accept (``nperseg >= 2``,
``0 <= overlap < 1``, ``df > 0``, ``0 <= f_min < f_max``, finite numbers).
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from modalid.errors import ManifestError
from modalid.manifest import read_manifest

pytestmark = pytest.mark.filterwarnings(
    "ignore:mypy_extensions.TypedDict is deprecated:DeprecationWarning")
FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                phases=(Phase.explicit, Phase.generate),
                suppress_health_check=[HealthCheck.too_slow])

BASE = """[campaign]
name = "fuzz"
description = "one test"

[defaults]
force = "force"
response = "acc"
band = [2000.0, 3100.0]
estimator = "H1"
window = "rect"
nperseg = 8192
overlap = 0.0
method = "sdof"
survey_band = [500.0, 6400.0]

[[test]]
id = "closed"
label = "completely closed"
record = "pod_closed.uff"
pod_length_mm = 760.2
"""

# wrong values per key: wrong types, out of range, NaN / inf, unknown names
WRONG = {
    "force": ("5", "true", "[1, 2]", '""'),
    "response": ("5", "false", "{ a = 1 }", '""'),
    "band": ('"x"', "[1.0]", "[3000.0, 2000.0]", "[0.0, inf]", "[nan, 10.0]", "[-10.0, 10.0]",
             "5"),
    "survey_band": ('"x"', "[6400.0, 500.0]", "[500.0, inf]", "[]"),
    "estimator": ('"H7"', "1", "true"),
    "window": ('"furlong"', "2", '""'),
    "df": ("0.0", "-2.0", "nan", "inf", '"x"', "-1e200"),
    "nperseg": ("0", "1", "-256", "1.5", '"x"', "true"),
    "overlap": ("1.0", "1.5", "-0.1", "nan", "-1e200", '"x"', "inf"),
    "method": ('"bogus"', "3", "[]"),
    "exp_decay": ("-1.0", "nan", '"x"', "inf"),
    "pod_length_mm": ('"abc"', "-1.0", "0.0", "nan", "inf", "[1, 2]", "true"),
    "pod_length": ('"abc"', "-0.5", "0", "inf"),
    "record": ("5", "[1]", "true"),
    "label": ("[1, 2]", "{ a = 1 }"),
    "id": ("[1, 2]", "{ a = 1 }"),
    "name": ("5", "[1]", "true"),
    "description": ("5", "[1]"),
}
SECTION_KEYS = {
    "defaults": [k for k in WRONG if k not in ("pod_length_mm", "pod_length", "record", "label",
                                               "id", "name", "description")],
    "test": [k for k in WRONG if k not in ("name", "description")],
    "campaign": ["name", "description"],
}


def _with(section: str, key: str, value: str) -> str:
    """BASE with ``key = value`` set (replaced or added) in ``section``."""
    lines = BASE.splitlines()
    if key == "df":                   # df replaces nperseg (one of the two)
        lines = [ln for ln in lines if not ln.startswith("nperseg")]
    header = "[[test]]" if section == "test" else f"[{section}]"
    start = lines.index(header) + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("[")), len(lines))
    for i in range(start, end):
        if re.match(rf"{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}"
            break
    else:
        if key == "pod_length":       # replaces pod_length_mm (one of the two per test)
            lines = [ln for ln in lines if not ln.startswith("pod_length_mm")]
            end -= 1
        lines.insert(end if end < len(lines) else len(lines), f"{key} = {value}")
    return "\n".join(lines) + "\n"


def _assert_refused(path: Path, section: str, key: str) -> None:
    """The manifest at ``path`` is refused as the module documents, naming the file and key."""
    if section != "test":
        with pytest.raises(ManifestError, match=re.escape(key)) as info:
            read_manifest(path)
        assert "manifest.toml" in str(info.value)
        return
    try:
        (test,) = read_manifest(path).tests
        message = test.error
    except ManifestError as err:  # a test entry too broken to name (no usable id)
        message = str(err)
    assert message is not None, f"{key}: accepted"
    assert key in message and "manifest.toml" in message


def test_base_manifest_reads(tmp_path):
    path = tmp_path / "manifest.toml"
    path.write_text(BASE)
    manifest = read_manifest(path)
    assert [t.id for t in manifest.tests] == ["closed"]
    assert manifest.tests[0].pod_length == pytest.approx(0.7602)


@FUZZ
@given(data=st.data())
def test_wrong_value_is_refused_naming_the_key(data):
    section = data.draw(st.sampled_from(sorted(SECTION_KEYS)), label="section")
    key = data.draw(st.sampled_from(SECTION_KEYS[section]), label="key")
    value = data.draw(st.sampled_from(WRONG[key]), label="value")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "manifest.toml"
        path.write_text(_with(section, key, value))
        _assert_refused(path, section, key)


CASES = [(section, key, value) for section, keys in sorted(SECTION_KEYS.items())
         for key in keys for value in WRONG[key]]


@pytest.mark.parametrize(("section", "key", "value"), CASES,
                         ids=[f"{s}.{k}={v}" for s, k, v in CASES])
def test_every_wrong_value_is_refused(tmp_path, section, key, value):
    """The whole table of wrong values, one case each (the property above samples it)."""
    path = tmp_path / "manifest.toml"
    path.write_text(_with(section, key, value))
    _assert_refused(path, section, key)


def _without(table: str) -> str:
    """BASE without ``[table]`` and its keys."""
    head, rest = BASE.split(f"[{table}]\n", 1)
    return head + rest[rest.index("\n["):].lstrip("\n")


@pytest.mark.parametrize(("text", "named"), [
    ('campaign = "x"\n' + _without("campaign"), "campaign"),
    ("defaults = 5\n" + _without("defaults"), "defaults"),
    (BASE.split("[[test]]")[0] + "test = [1, 2]\n", "test"),
    (BASE + '\n[[tests]]\nid = "open"\nrecord = "pod_open.uff"\npod_length_mm = 968.9\n',
     "tests"),
    (BASE + "\n[extra]\nkey = 1\n", "extra"),
    (BASE.replace('name = "fuzz"', 'name = "fuzz"\nnmae = "typo"'), "nmae"),
], ids=["campaign-a-string", "defaults-a-number", "test-a-list", "tests-misspelt",
        "unknown-table", "unknown-campaign-key"])
def test_malformed_tables_raise_manifest_error(tmp_path, text, named):
    path = tmp_path / "manifest.toml"
    path.write_text(text)
    with pytest.raises(ManifestError, match=re.escape(named)) as info:
        read_manifest(path)
    assert "manifest.toml" in str(info.value)


def test_folder_as_manifest_raises_manifest_error(tmp_path):
    folder = tmp_path / "manifest.toml"
    folder.mkdir()
    with pytest.raises(ManifestError, match="manifest.toml"):
        read_manifest(folder)


@pytest.mark.parametrize("content", [b"", b"\xff\xfe[campaign]\n", b"[campaign\n"])
def test_unreadable_manifest_raises_manifest_error(tmp_path, content):
    path = tmp_path / "manifest.toml"
    path.write_bytes(content)
    with pytest.raises(ManifestError, match="manifest.toml"):
        read_manifest(Path(path))
