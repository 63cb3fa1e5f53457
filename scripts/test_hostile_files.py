"""Shape and path files edited as a user's h5py script would: attributes
written as numpy byte strings are read as text; an attribute that is not
UTF-8 text is refused with its name, and no raw byte of it reaches the
message; a path file of format 5 with an array missing or of the wrong
length along `image` is refused by the package naming the array.

The binary is taken from $PELLICLE_BIN (default: target/release/pellicle).
Run with:  python -m pytest -q scripts
"""
import shutil
import subprocess

import h5py
import numpy as np
import pytest

from testsupport import REPO, pellicle_bin

CONFIG = REPO / "configs" / "default.toml"


@pytest.fixture(scope="module")
def shape(tmp_path_factory):
    """A shape file of the default scene (the twist:2 minimum)."""
    out = tmp_path_factory.mktemp("hostile") / "shape.h5"
    run = subprocess.run([pellicle_bin(), "relax", CONFIG, "--guess", "twist:2",
                          "--no-estimate", "-o", out], capture_output=True)
    assert run.returncode == 0, run.stderr
    return out


def edited(shape, name, edit):
    """A copy of `shape` named `name` with `edit(h5py.File)` applied."""
    path = shape.with_name(name)
    shutil.copy(shape, path)
    with h5py.File(path, "a") as f:
        edit(f)
    return path


def relax_from(path, tmp_path):
    """`relax --guess PATH` (which reads the shape); its completed process."""
    return subprocess.run([pellicle_bin(), "relax", CONFIG, "--guess", str(path),
                           "--no-estimate", "-o", tmp_path / "out.h5"], capture_output=True)


def test_byte_string_attributes_are_read_as_text(shape, tmp_path):
    def to_bytes(f):
        for key in ("format", "scene"):
            f.attrs[key] = np.bytes_(f.attrs[key].encode())
    path = edited(shape, "bytes.h5", to_bytes)
    with h5py.File(path) as f:
        assert f.attrs.get_id("format").get_type().is_variable_str() is False
    run = relax_from(path, tmp_path)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("kind", ["fixed", "variable"])
def test_an_attribute_that_is_not_utf8_is_refused_by_name(shape, tmp_path, kind):
    def garble(f):
        del f.attrs["scene"]
        if kind == "fixed":
            f.attrs["scene"] = np.bytes_(b"\xff\xfe")
        else:
            f.attrs.create("scene", b"\xff\xfe", dtype=h5py.string_dtype("utf-8"))
    path = edited(shape, f"garbled-{kind}.h5", garble)
    run = relax_from(path, tmp_path)
    assert run.returncode == 1
    assert b"scene" in run.stderr and b"not UTF-8" in run.stderr, run.stderr
    assert b"\xff" not in run.stderr and b"\xfe" not in run.stderr
    assert len(run.stderr.decode().strip().splitlines()) == 1


@pytest.fixture(scope="module")
def band(tmp_path_factory):
    """A path file of format 5 (stacked images) of a small scene."""
    d = tmp_path_factory.mktemp("hostile-band")
    out = d / "band.h5"
    run = subprocess.run([pellicle_bin(), "neb", REPO / "tests" / "data" / "format-v4" / "tiny.toml",
                          "--no-estimate", "-o", out], capture_output=True)
    assert run.returncode == 0, run.stderr
    return out


def _short(f, name):
    data = f[name][()]
    del f[name]
    f[name] = data[:-1]


@pytest.mark.parametrize("edit, names", [
    (lambda f: _short(f, "images/tau"), ["images/tau", "shape"]),
    (lambda f: _short(f, "images/energy"), ["images/energy", "shape"]),
    (lambda f: f.__delitem__("images/r"), ["images", "`r`"]),
    (lambda f: f.__delitem__("images/coefficients"), ["images", "`coefficients`"]),
    (lambda f: _short(f, "images/coefficients/psi"), ["images/coefficients/psi"]),
])
def test_an_edited_format_5_path_file_is_refused_by_the_package_naming_the_array(band, edit, names):
    import pellicle
    path = edited(band, "edited.h5", edit)
    with pytest.raises(ValueError) as e:
        pellicle.open_path(path)
    message = str(e.value)
    assert str(path) in message
    for n in names:
        assert n in message, message
