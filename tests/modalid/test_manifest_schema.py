"""The manifest's declared schema: whole-manifest errors raise, a test's own errors fail that
test only, and the campaign still runs the others."""

import re
import shutil
import tomllib

import pytest
from modalid_datasets import dataset_path

from modalid.campaign import run_campaign
from modalid.errors import ManifestError
from modalid.manifest import read_manifest

CAMPAIGN = dataset_path("pod_campaign")

BASE = """
[campaign]
name = "pods"
[defaults]
force = "force"
response = "acc"
band = [2000, 3000]
[[test]]
id = "closed"
record = "a.uff"
pod_length_mm = 760.2
[[test]]
id = "open"
record = "b.uff"
pod_length_mm = 968.9
"""


def _write(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("test = [1, 2]\n", r"m.toml: test 1 must be a \[\[test\]\] table"),
        ('campaign = "x"\n' + BASE.replace("[campaign]\n", "[other]\n"),
         r"unknown top-level table\(s\) or key\(s\) other"),
        ('campaign = "x"\n[[test]]\nrecord = "a.uff"\n', r"\[campaign\] must be a table"),
        (BASE.replace("[[test]]", "[[tests]]"),
         r"unknown top-level .* tests \(known: \[campaign\], \[defaults\], \[\[test\]\]\)"),
        (BASE + "\n[extra]\nx = 1\n", r"extra \(known"),
        (BASE.replace('name = "pods"', 'name = "pods"\nowner = "me"'),
         r"owner in \[campaign\] \(known: name, description\)"),
        (BASE.replace('name = "pods"', 'name = "../up"'), "folder name"),
        (BASE.replace('name = "pods"', "name = 5"), "folder name"),
        (BASE.replace('response = "acc"', 'response = "acc"\nwindw = "rect"'),
         r"windw in \[defaults\] \(known: force, response, band"),
        (BASE.replace('response = "acc"', 'response = "acc"\noverlap = 1.0'),
         r"\[defaults\]: overlap must be a fraction in \[0, 1\), got 1.0"),
        (BASE.replace('response = "acc"', 'response = "acc"\nestimator = "H7"'),
         r"\[defaults\]: estimator must be one of H1, H2, Hv, got 'H7'"),
        (BASE.replace('response = "acc"', 'response = "acc"\ndf = 2\nnperseg = 8192'),
         "df .* or nperseg .* not both"),
        (BASE.replace('id = "open"', 'id = "a/b"'), r"test 2: id must be"),
        (BASE.replace('id = "open"', "id = 3"), r"test 2: id must be"),
        ("[campaign]\nname = 'x'\n", r"no \[\[test\]\] entries"),
    ],
)
def test_whole_manifest_errors_name_file_and_key(tmp_path, text, match):
    with pytest.raises(ManifestError, match=match):
        read_manifest(_write(tmp_path, text))


def test_a_manifest_cut_inside_its_last_line_is_refused(tmp_path):
    # cut inside the second test's pod length: valid TOML, a different campaign
    text = BASE[:BASE.index("968.9") + 2]
    assert len(tomllib.loads(text)["test"]) == 2  # the cut file parses: no format error
    with pytest.raises(ManifestError, match=r"m.toml: the last line has no line end"):
        read_manifest(_write(tmp_path, text))
    cut = BASE[:BASE.rindex("[[test]]") - 1]  # one whole test gone, no line end either
    with pytest.raises(ManifestError, match=r"m.toml: the last line has no line end"):
        read_manifest(_write(tmp_path, cut))
    assert len(read_manifest(_write(tmp_path, cut + "\n")).tests) == 1  # a line-boundary cut


def test_a_folder_as_manifest(tmp_path):
    with pytest.raises(ManifestError, match=f"{tmp_path.name}: is a folder"):
        read_manifest(tmp_path)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        ('pod_length_mm = "abc"', r"test 2 'open': pod_length_mm must be a number \[mm\]"),
        ("pod_length_mm = -5", r"test 2 'open': pod_length_mm must be > 0"),
        ("pod_length_mm = nan", r"pod_length_mm must be finite"),
        ("pod_length = 0.9\npod_length_mm = 900", "not both"),
        ("overlap = 1.5", r"test 2 'open': overlap must be a fraction in \[0, 1\)"),
        ("overlap = -1e200", r"overlap must be a fraction"),
        ('window = "furlong"', "window must be one of hann, rect, force-exponential"),
        ('estimator = "H7"', "estimator must be one of"),
        ("nperseg = 1", r"nperseg must be an integer >= 2 \[samples\], got 1"),
        ("nperseg = 8192.0", "nperseg must be an integer"),
        ("df = 0", r"df must be > 0 \[Hz\]"),
        ('method = "fft"', "method must be one of sdof, circle"),
        ("band = [2000, inf]", r"band must be \[f_min, f_max\]"),
        ("band = [2000, true]", r"band must be \[f_min, f_max\]"),
        ("survey_band = [10]", r"survey_band must be"),
        ('force = ""', "force must be non-empty text"),
        ("record = 5", "record must be non-empty text"),
        ("label = 7", "label must be non-empty text"),
        ("exp_decay = 3.0", "exp_decay applies to window = 'force-exponential' only"),
        ('window = "force-exponential"\nexp_decay = -1', r"exp_decay must be >= 0"),
        ("pod_lenght = 0.9", r"unknown key\(s\) pod_lenght \(known: id, record"),
    ],
)
def test_a_bad_test_entry_fails_that_test_only(tmp_path, edit, match):
    if edit.startswith("pod_length"):
        text = BASE.replace("pod_length_mm = 968.9", edit)
    elif edit.startswith("record = "):
        text = BASE.replace('record = "b.uff"', edit)
    else:
        text = BASE.replace('record = "b.uff"', f'record = "b.uff"\n{edit}')
    manifest = read_manifest(_write(tmp_path, text))
    closed, opened = manifest.tests
    assert closed.error is None
    assert opened.error is not None
    assert str(tmp_path / "m.toml") in opened.error
    assert pytest.approx(0.7602) == closed.pod_length
    assert re.search(match, opened.error), opened.error


def test_missing_record_and_required_settings_fail_the_test(tmp_path):
    text = BASE.replace('record = "b.uff"\n', "").replace('response = "acc"\n', "")
    text += '[[test]]\nid = "third"\nrecord = "c.uff"\nresponse = "acc"\n'
    closed, opened, third = read_manifest(_write(tmp_path, text)).tests
    assert "'response' not given" in closed.error
    assert "no 'record' given" in opened.error
    assert third.error is None


def test_a_test_giving_nperseg_replaces_the_defaults_df(tmp_path):
    text = BASE.replace('response = "acc"', 'response = "acc"\ndf = 2').replace(
        'record = "b.uff"', 'record = "b.uff"\nnperseg = 4096')
    closed, opened = read_manifest(_write(tmp_path, text)).tests
    assert closed.settings["df"] == 2.0 and "nperseg" not in closed.settings
    assert opened.settings["nperseg"] == 4096 and "df" not in opened.settings


def test_campaign_runs_the_other_tests_when_one_entry_is_bad(tmp_path):
    for path in CAMPAIGN.iterdir():
        shutil.copy(path, tmp_path / path.name)
    manifest = tmp_path / "manifest.toml"
    text = manifest.read_text().replace("pod_length_mm = 864.55", 'pod_length_mm = "abc"')
    manifest.write_text(text.replace('id = "open"', 'id = "open"\noverlap = 1.5'))
    result = run_campaign(read_manifest(manifest))
    status = {t.spec.id: t.ok for t in result.tests}
    assert status == {"closed": True, "semi_open": False, "open": False}
    semi, opened = result.tests[1:]
    assert "pod_length_mm must be a number" in semi.error
    assert "overlap must be a fraction" in opened.error
    assert result.pod_table is not None and result.pod_table.n_rows == 1


def test_exp_decay_sets_the_force_exponential_window(tmp_path):
    shutil.copy(CAMPAIGN / "pod_closed.uff", tmp_path / "pod_closed.uff")
    manifest = _write(tmp_path, BASE.split("[[test]]")[0] + '''
[[test]]
id = "closed"
record = "pod_closed.uff"
pod_length_mm = 760.2
window = "force-exponential"
exp_decay = 5.0
nperseg = 8192
''')
    (test,) = run_campaign(read_manifest(manifest)).tests
    assert test.frf is not None
    assert test.frf.window_decay_rate == 5.0  # the manifest's rate reached the estimator
