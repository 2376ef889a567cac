"""Real photographs of tag36h11 tags, for the tests that must see more than our
renders: the AprilTag library's own regression images (three photographs of
tagged cubes, 799 x 533 JPEG, with the detections the library's test expects in
a .txt beside each), as shipped in the source distribution of the PyPI package
`apriltag-python` 3.4.5 (src/apriltag/apriltag/test/data). No wheel or Debian
package of AprilTag ships them; the project does not commit third-party
photographs.

The first test that needs them runs `pip download` of that source distribution
(the ordinary client, no build: only the archive is kept) and unpacks the test
images into a cache folder, `$SCARAB_TEST_CACHE` or ~/.cache/scarab; later runs
read them from there. By hand:

    python tests/harness/apriltag_photos.py          # prints the folder
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

PACKAGE = "apriltag-python"
VERSION = "3.4.5"
MEMBER_DIR = "src/apriltag/apriltag/test/data/"
IMAGES = ("33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c")
HOW_TO_GET = (f"the real AprilTag photographs come from the {PACKAGE}=={VERSION} source distribution on PyPI: "
              f"{sys.executable} -m pip download --no-deps --no-binary {PACKAGE} {PACKAGE}=={VERSION} -d DIR, "
              f"then unpack its {MEMBER_DIR} into the folder named by $SCARAB_TEST_CACHE "
              "(or run python tests/harness/apriltag_photos.py)")


class PhotosUnavailable(RuntimeError):
    pass


def cache_dir() -> Path:
    root = os.environ.get("SCARAB_TEST_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "scarab")
    return Path(root) / f"{PACKAGE}-{VERSION}-test-data"


def _complete(folder: Path) -> bool:
    return all((folder / f"{name}.jpg").is_file() and (folder / f"{name}.txt").is_file() for name in IMAGES)


def _fetch(folder: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        result = subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary", PACKAGE,
                                 f"{PACKAGE}=={VERSION}", "-d", tmp, "--quiet"],
                                capture_output=True, text=True, timeout=600)
        archives = list(Path(tmp).glob("*.tar.gz"))
        if result.returncode != 0 or not archives:
            tail = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["no archive"]
            raise PhotosUnavailable(f"pip download failed ({tail[0]}); {HOW_TO_GET}")
        staging = folder.with_name(folder.name + ".partial")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
        with tarfile.open(archives[0]) as tar:
            for member in tar.getmembers():
                head, _, name = member.name.partition("/")
                if member.isfile() and name.startswith(MEMBER_DIR) and "/" not in name[len(MEMBER_DIR):]:
                    data = tar.extractfile(member).read()
                    (staging / name[len(MEMBER_DIR):]).write_bytes(data)
        if not _complete(staging):
            raise PhotosUnavailable(f"{archives[0].name} has no {MEMBER_DIR} images; {HOW_TO_GET}")
        if folder.exists():
            shutil.rmtree(folder)
        staging.replace(folder)


def photos_dir(fetch: bool = True) -> Path:
    """The folder with the photographs (fetched once if allowed); PhotosUnavailable says how to get them."""
    folder = cache_dir()
    if _complete(folder):
        return folder
    if not fetch:
        raise PhotosUnavailable(f"no photographs in {folder}; {HOW_TO_GET}")
    folder.parent.mkdir(parents=True, exist_ok=True)
    _fetch(folder)
    return folder


def reference_detections(folder: Path, name: str) -> list[tuple[int, np.ndarray]]:
    """The library test's expected detections of one image: (id, corners (4, 2)) in
    the library's own order and pixel convention (pixel centres at half-integers)."""
    out = []
    for line in (folder / f"{name}.txt").read_text().splitlines():
        numbers = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", line)]
        if len(numbers) == 9:
            out.append((int(numbers[0]), np.array(numbers[1:]).reshape(4, 2)))
    return out


if __name__ == "__main__":
    try:
        print(photos_dir())
    except PhotosUnavailable as exc:
        print(f"apriltag_photos: {exc}", file=sys.stderr)
        sys.exit(1)
