"""Where a real camera's frames come from: the source strings of the boat config
(`cameras[].source`) and of `scarab vision run --source`, and one blocking
reader per kind. Readers block (a V4L2 read waits for the next exposure, an RTSP
open can take seconds), so they run on a thread of their own
(onboard/perception/camera_feed.py), never on the event loop.

    v4l2:///dev/video0   v4l2:/dev/v4l/by-id/usb-...-video-index0   /dev/video0
                         a V4L2 device (OpenCV's V4L2 backend), with size, rate, pixel format
    gst:PIPELINE         a GStreamer pipeline ending in appsink (needs an OpenCV built
                         with GStreamer: docs/field-camera.md)
    rtsp://...  http(s)://...   a network stream (OpenCV's FFmpeg backend)
    file:PATH            a video file, or a folder of images (sorted by name), or a
                         folder written by FrameRecorder (its index.json has the times)

A reader gives grey uint8 images (colour and 16-bit are converted) with the
monotonic time the read returned and, for files, the frame's time in the file
(`media_ms`: from the video's frame rate, the folder's `rate_hz`, or the
recording's own time stamps).
"""
from __future__ import annotations

import json
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from onboard.perception.camera_model import CameraInfo, CameraModelError
from onboard.perception.frame import FrameError, check_gray8

SOURCE_FORMS = ("v4l2:///dev/videoN (or v4l2:/dev/v4l/by-id/..., /dev/videoN)", "gst:PIPELINE",
                "rtsp://HOST/PATH", "http(s)://HOST/PATH", "file:PATH (a video or a folder of images)")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".pnm", ".bmp", ".tif", ".tiff")
RECORDING_INDEX = "index.json"
RECORDING_FORMAT = "scarab-frames-1"


class CameraOpenError(RuntimeError):
    """A source that cannot start; the message says which and why."""


@dataclass(frozen=True)
class SourceSpec:
    kind: str              # v4l2 | gst | url | file
    target: str | int      # device path or index, pipeline, URL, path
    text: str              # as written

    @property
    def live(self) -> bool:
        return self.kind != "file"

    def describe(self) -> str:
        return {"v4l2": f"V4L2 device {self.target}", "gst": f"GStreamer pipeline {self.target!r}",
                "url": f"stream {self.target}", "file": f"file {self.target}"}[self.kind]


def parse_source(text: str, allow_bare_path: bool = False) -> SourceSpec:
    """A source string -> SourceSpec; ValueError naming the forms expected.
    `allow_bare_path`: an existing file or folder without `file:` is a file source."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"expected a camera source ({'; '.join(SOURCE_FORMS)}), got {text!r}")
    s = text.strip()
    if s.startswith("v4l2:"):
        target = re.sub(r"^v4l2:(//)?", "", s)
        if target.isdigit():
            return SourceSpec("v4l2", int(target), s)
        if not target.startswith("/dev/"):
            raise ValueError(f"expected v4l2:///dev/videoN or v4l2:/dev/v4l/by-id/..., got {text!r}")
        return SourceSpec("v4l2", target, s)
    if s.startswith("/dev/video") or s.startswith("/dev/v4l/"):
        return SourceSpec("v4l2", s, s)
    if s.startswith("gst:"):
        pipeline = s[4:].strip()
        if "appsink" not in pipeline:
            raise ValueError(f"a GStreamer pipeline must end in appsink (e.g. gst:libcamerasrc ! "
                             f"videoconvert ! appsink), got {text!r}")
        return SourceSpec("gst", pipeline, s)
    if re.match(r"^(rtsp|rtsps|http|https)://\S+$", s):
        return SourceSpec("url", s, s)
    if s.startswith("file:"):
        path = s[5:]
        if path.startswith("//"):
            path = path[2:]
        if not path:
            raise ValueError(f"expected file:PATH, got {text!r}")
        return SourceSpec("file", path, s)
    if allow_bare_path and os.path.exists(s):
        return SourceSpec("file", s, s)
    raise ValueError(f"expected a camera source ({'; '.join(SOURCE_FORMS)}), got {text!r}")


def opencv_has_gstreamer() -> bool:
    m = re.search(r"GStreamer:\s*(\S+)", cv2.getBuildInformation())
    return bool(m and m.group(1).upper() != "NO")


def to_gray8(image: np.ndarray) -> np.ndarray:
    """What VideoCapture or imread returns (BGR, BGRA, grey, 16-bit) -> grey uint8."""
    if image is None:
        raise FrameError("camera returned no image")
    if image.dtype == np.uint16:
        image = (image >> 8).astype(np.uint8)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    return check_gray8(image)


@dataclass(frozen=True)
class CaptureSettings:
    """What to ask of a live device (0 / '': leave it as it is)."""
    width_px: int = 0
    height_px: int = 0
    rate_hz: float = 0.0
    pixel_format: str = ""           # V4L2 FOURCC: MJPG, YUYV, GREY, ...


@dataclass(frozen=True)
class RawFrame:
    image: np.ndarray                # grey uint8
    mono_s: float                    # time.monotonic() when the read returned
    media_ms: int | None = None      # files: the frame's time in the file
    name: str | None = None          # files: the image's name
    camera: CameraInfo | None = None  # recordings: the camera the index gives


class FrameReader:
    """A blocking reader: open(), then read() until it returns None (a file's end)."""
    live = False
    description = "camera"
    notes: tuple[str, ...] = ()      # what the device gave instead of what was asked

    def open(self) -> None:
        raise NotImplementedError

    def read(self) -> RawFrame | None:
        raise NotImplementedError

    def close(self) -> None:
        pass


class CaptureReader(FrameReader):
    """cv2.VideoCapture: a V4L2 device, a GStreamer pipeline, a network stream or a
    video file. A live source that fails to read raises CameraOpenError (the feed
    reopens it); a file ends with None."""

    def __init__(self, spec: SourceSpec, settings: CaptureSettings = CaptureSettings()):
        self.spec = spec
        self.settings = settings
        self.live = spec.live
        self.description = spec.describe()
        self._capture: cv2.VideoCapture | None = None
        self._index = 0
        self.fps = 0.0

    def open(self) -> None:
        spec = self.spec
        if spec.kind == "gst" and not opencv_has_gstreamer():
            raise CameraOpenError(f"cannot open {self.description}: this OpenCV was built without GStreamer "
                                  "(use Debian's python3-opencv: docs/field-camera.md)")
        api = {"v4l2": cv2.CAP_V4L2, "gst": cv2.CAP_GSTREAMER, "url": cv2.CAP_FFMPEG, "file": cv2.CAP_ANY}[spec.kind]
        if spec.kind == "file" and not os.path.isfile(str(spec.target)):
            raise CameraOpenError(f"cannot open {self.description}: no such file")
        capture = cv2.VideoCapture(spec.target, api)
        if not capture.isOpened():
            capture.release()
            raise CameraOpenError(f"cannot open {self.description}")
        if spec.kind == "v4l2":
            self.notes = _apply_v4l2_settings(capture, self.settings)
        self.fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
        self._capture = capture
        self._index = 0

    @property
    def frame_count(self) -> int | None:
        """A video file's length in frames, as its container says (None: unknown or live)."""
        if self.live or self._capture is None:
            return None
        return int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT) or 0) or None

    def read(self) -> RawFrame | None:
        if self._capture is None:
            self.open()
        capture = self._capture
        if not capture.grab():                 # the exposure is in: stamp it before decoding
            if not self.live:
                return None
            raise CameraOpenError(f"{self.description}: read failed (unplugged or stream ended)")
        mono_s = time.monotonic()
        ok, image = capture.retrieve()
        if not ok:
            if not self.live:
                return None
            raise CameraOpenError(f"{self.description}: could not decode a frame")
        media_ms = None
        if not self.live:
            media_ms = int(round(self._index * 1000.0 / self.fps)) if self.fps > 0 else None
        self._index += 1
        return RawFrame(to_gray8(image), mono_s, media_ms)

    def close(self) -> None:
        capture, self._capture = self._capture, None
        if capture is not None:
            capture.release()


def _apply_v4l2_settings(capture: cv2.VideoCapture, s: CaptureSettings) -> tuple[str, ...]:
    """Pixel format first, then size, then rate (the order V4L2 drivers honour);
    what the device answers is read back and any difference returned as a note."""
    if s.pixel_format:
        capture.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*s.pixel_format.ljust(4)[:4]))
    if s.width_px and s.height_px:
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, s.width_px)
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, s.height_px)
    if s.rate_hz:
        capture.set(cv2.CAP_PROP_FPS, s.rate_hz)
    notes = []
    width, height = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
    if s.width_px and (width, height) != (s.width_px, s.height_px):
        notes.append(f"asked for {s.width_px}x{s.height_px}, the device gives {width}x{height}")
    fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
    if s.rate_hz and fps and abs(fps - s.rate_hz) > 0.01 * s.rate_hz:
        notes.append(f"asked for {s.rate_hz:g} Hz, the device gives {fps:g} Hz")
    if s.pixel_format:
        code = int(capture.get(cv2.CAP_PROP_FOURCC))
        got = "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4)).strip("\0 ")
        if got and got != s.pixel_format:
            notes.append(f"asked for pixel format {s.pixel_format}, the device gives {got}")
    return tuple(notes)


def _natural_key(name: str) -> list:
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", name)]


class FolderReader(FrameReader):
    """A folder of images, in name order, `rate_hz` apart in media time; or a
    FrameRecorder folder (index.json), its frames of camera `camera_name` (or of its
    only camera) at their recorded autopilot times."""

    def __init__(self, folder: str | os.PathLike, rate_hz: float = 0.0, camera_name: str | None = None):
        self.folder = Path(folder)
        self.rate_hz = rate_hz
        self.camera_name = camera_name
        self.description = f"image folder {self.folder}"
        self.entries: list[tuple[str, int | None, CameraInfo | None]] = []
        self._next = 0

    def open(self) -> None:
        if not self.folder.is_dir():
            raise CameraOpenError(f"cannot open {self.description}: no such folder")
        if (self.folder / RECORDING_INDEX).exists():
            self.entries = _recording_entries(self.folder, self.camera_name)
        else:
            names = sorted((p.name for p in self.folder.iterdir()
                            if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES), key=_natural_key)
            period_ms = 1000.0 / self.rate_hz if self.rate_hz > 0 else None
            self.entries = [(n, None if period_ms is None else int(round(i * period_ms)), None)
                            for i, n in enumerate(names)]
        if not self.entries:
            raise CameraOpenError(f"cannot open {self.description}: no images in it "
                                  f"({', '.join(IMAGE_SUFFIXES)})")
        self._next = 0

    def __len__(self) -> int:
        return len(self.entries)

    def read(self) -> RawFrame | None:
        """The next image; one that cannot be read raises FrameError (the caller
        counts it and reads on)."""
        if self._next >= len(self.entries):
            return None
        name, media_ms, camera = self.entries[self._next]
        self._next += 1
        image = cv2.imread(str(self.folder / name), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise FrameError(f"cannot read image {self.folder / name}")
        return RawFrame(to_gray8(image), time.monotonic(), media_ms, name, camera)


def _recording_entries(folder: Path, camera_name: str | None) -> list[tuple[str, int, CameraInfo]]:
    """The entries of one camera of a recording: `camera_name`'s, or its only camera's."""
    cameras, frames = load_playback_index(folder)
    if camera_name is None or camera_name not in cameras:
        if len(cameras) != 1:
            raise CameraOpenError(f"{folder / RECORDING_INDEX} holds cameras {', '.join(sorted(cameras))}, "
                                  f"not {camera_name!r}: name the camera as the recording does")
        camera_name = next(iter(cameras))
    return [(e["file"], e["time_boot_ms"], cameras[camera_name]) for e in frames if e["camera"] == camera_name]


def make_reader(spec: SourceSpec, settings: CaptureSettings = CaptureSettings(),
                camera_name: str | None = None) -> FrameReader:
    if spec.kind == "file" and os.path.isdir(str(spec.target)):
        return FolderReader(spec.target, settings.rate_hz, camera_name)
    return CaptureReader(spec, settings)


def load_playback_index(folder: str | os.PathLike) -> tuple[dict[str, CameraInfo], list[dict]]:
    """(cameras, frame entries) of a FrameRecorder folder; CameraOpenError says what is wrong."""
    path = Path(folder) / RECORDING_INDEX
    try:
        index = json.loads(path.read_text())
    except FileNotFoundError:
        raise CameraOpenError(f"no recording at {folder} ({RECORDING_INDEX} missing)") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise CameraOpenError(f"cannot read {path}: {exc}") from None
    if not isinstance(index, dict) or index.get("format") != RECORDING_FORMAT:
        raise CameraOpenError(f"{path} is not a {RECORDING_FORMAT} index")
    try:
        cameras = {name: CameraInfo.from_wire(dict(wire, camera=name)) for name, wire in index["cameras"].items()}
        frames = list(index["frames"])
        for i, entry in enumerate(frames):
            if not (isinstance(entry, dict) and isinstance(entry.get("file"), str)
                    and isinstance(entry.get("time_boot_ms"), int) and entry.get("camera") in cameras):
                raise CameraOpenError(f"{path}: frame entry {i} is malformed: {entry!r}")
    except (KeyError, TypeError, AttributeError, CameraModelError) as exc:
        raise CameraOpenError(f"{path}: bad index ({exc})") from None
    return cameras, frames
