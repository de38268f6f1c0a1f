"""identify_campaign: the library call behind 'modalid identify'."""

import numpy as np
import pytest
from modalid_datasets import dataset_path

from modalid.errors import OutputPathError
from modalid.report.identification import identify_campaign

CAMPAIGN = dataset_path("pod_campaign")


def test_identify_campaign_writes_the_outputs_and_logs_only_when_asked(tmp_path, capsys):
    lines = []
    result, out = identify_campaign(str(CAMPAIGN / "manifest.toml"), str(tmp_path / "out"),
                                    report=False, log=lines.append)
    assert out == tmp_path / "out"
    assert result.ok
    # the bundled campaign's pod table (Table 1 of the paper): K_T at the three pod lengths
    np.testing.assert_allclose([t.stiffness.k_static for t in result.tests],
                               [2.5e8, 1.46e8, 1.05e8], rtol=0.03)
    names = {p.name for p in out.iterdir()}
    assert {"campaign.json", "pod_table.csv", "pod_table.json"} <= names
    assert "identification_report.html" not in names
    assert lines[0].startswith("identify: campaign ") and lines[0].endswith(", 3 tests")
    assert [line.split("]")[0] for line in lines[1:]] == ["  [1/3", "  [2/3", "  [3/3"]
    assert capsys.readouterr().out == ""  # no log: nothing printed
    identify_campaign(CAMPAIGN / "manifest.toml", out, report=False)
    assert capsys.readouterr().out == ""


def test_identify_campaign_never_writes_over_an_input(tmp_path):
    with pytest.raises(OutputPathError, match="pod_campaign"):
        identify_campaign(CAMPAIGN / "manifest.toml", CAMPAIGN, report=False)
