"""write_frf: the writer chosen by the suffix, read back by read_frf; bad suffixes refused."""

import numpy as np
import pytest

from modalid.errors import OutputPathError
from modalid.frf import FRF
from modalid.io import read_frf, write_frf
from modalid.records import Channel
from modalid.units import Quantity


def _frf(rng, n_freq=65):
    freq = np.linspace(0.0, 512.0, n_freq)
    values = rng.normal(size=(1, 1, n_freq)) + 1j * rng.normal(size=(1, 1, n_freq))
    output = Channel("acc1", Quantity.ACCELERATION, node=3, direction="+Z")
    force = Channel("force", Quantity.FORCE, node=1)
    return FRF(freq, values, "accelerance", (output,), (force,),
               coherence=rng.uniform(0, 1, (1, n_freq)), n_averages=4)


# CSV holds round-trip decimals (exact); ASCII UFF 58 holds 12 significant digits
@pytest.mark.parametrize(("name", "rtol"), [("frf.csv", 0.0), ("frf.CSV", 0.0), ("frf.uff", 1e-11),
                                            ("frf.unv", 1e-11), ("frf.58", 1e-11)])
def test_suffix_chooses_the_writer(tmp_path, rng, name, rtol):
    frf = _frf(rng)
    path = write_frf(frf, str(tmp_path / name))
    assert path == tmp_path / name
    back = read_frf(path)
    np.testing.assert_allclose(back.values, frf.values, rtol=rtol, atol=0)
    np.testing.assert_allclose(back.freq, frf.freq, rtol=rtol, atol=0)
    assert back.output_names == ("acc1",)
    assert back.input_names == ("force",)


def test_unknown_suffix_is_refused(tmp_path, rng):
    with pytest.raises(OutputPathError, match=r"frf\.txt: unknown FRF output suffix \(use "
                                              r"\.58, \.csv, \.uff, \.unv\)"):
        write_frf(_frf(rng), tmp_path / "frf.txt")
    assert not (tmp_path / "frf.txt").exists()


def test_an_input_is_never_overwritten(tmp_path, rng):
    source = tmp_path / "run.csv"
    source.write_text("samples\n")
    with pytest.raises(OutputPathError, match="run.csv"):
        write_frf(_frf(rng), source, inputs=[source])
    assert source.read_text() == "samples\n"
