"""Image frames as read from a recording, and their decoding to pixels (docs/recordings.md#images).

A frame keeps its payload as stored (raw pixel rows, or a compressed file) and
decodes on demand, so a reader can stream frames without holding pixels, and a
frame that fails to decode fails alone: :meth:`ImageFrame.decode` raises an
``InputError`` naming the topic and the stamp, which the caller records against
that frame and goes on.

Decoded images follow OpenCV's conventions: ``(H, W)`` grey or ``(H, W, 3)``
BGR, ``uint8`` or ``uint16``, alpha dropped, Bayer mosaics demosaiced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.errors import InputError

#: Raw encodings (ROS ``sensor_msgs/Image``, Foxglove ``RawImage``) -> (channels, dtype, OpenCV conversion).
#: The conversion is a ``cv2.COLOR_*`` name applied after reading the rows, or None.
RAW_ENCODINGS: dict[str, tuple[int, str, str | None]] = {
    "mono8": (1, "u1", None),
    "8UC1": (1, "u1", None),
    "mono16": (1, "u2", None),
    "16UC1": (1, "u2", None),
    "bgr8": (3, "u1", None),
    "8UC3": (3, "u1", None),  # cv_bridge reads an untyped 3-channel image as BGR
    "rgb8": (3, "u1", "COLOR_RGB2BGR"),
    "bgra8": (4, "u1", "COLOR_BGRA2BGR"),
    "rgba8": (4, "u1", "COLOR_RGBA2BGR"),
    # ROS names the 2x2 cell from the top-left pixel; OpenCV's RGGB aliases use the same naming.
    "bayer_rggb8": (1, "u1", "COLOR_BayerRGGB2BGR"),
    "bayer_bggr8": (1, "u1", "COLOR_BayerBGGR2BGR"),
    "bayer_gbrg8": (1, "u1", "COLOR_BayerGBRG2BGR"),
    "bayer_grbg8": (1, "u1", "COLOR_BayerGRBG2BGR"),
    "bayer_rggb16": (1, "u2", "COLOR_BayerRGGB2BGR"),
    "bayer_bggr16": (1, "u2", "COLOR_BayerBGGR2BGR"),
    "bayer_gbrg16": (1, "u2", "COLOR_BayerGBRG2BGR"),
    "bayer_grbg16": (1, "u2", "COLOR_BayerGRBG2BGR"),
}
#: Compressed formats OpenCV decodes, as ``CompressedImage.format`` names them ("rgb8; jpeg compressed bgr8").
COMPRESSED_FORMATS = ("jpeg", "jpg", "png", "webp", "tiff", "bmp", "pgm", "ppm", "pnm")
#: ``compressedDepth`` payloads start with image_transport's ConfigHeader (int32 format, float32[2]).
COMPRESSED_DEPTH_HEADER = 12

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_JPEG_SOI = b"\xff\xd8"
_JPEG_EOI = b"\xff\xd9"


def format_stamp(stamp_ns: int) -> str:
    """A stamp for messages: seconds with nanosecond digits (``12.300000000 s``)."""
    return f"{stamp_ns // 1_000_000_000}.{stamp_ns % 1_000_000_000:09d} s"


@dataclass(frozen=True, kw_only=True, eq=False)  # ndarray data makes == ambiguous
class ImageFrame:
    """One image of one camera, as stored; :meth:`decode` gives the pixels.

    Parameters
    ----------
    stamp_ns : int
        Capture stamp, integer ns: ``header.stamp`` (ROS) or ``timestamp``
        (Foxglove), never the recorder's log time.
    camera_id : str
        ``cam0``, ``cam1``, ... (a key of ``Recording.cameras``).
    topic : str
        Topic the frame came from (folders: the image file, relative to the folder).
    data : bytes or ndarray
        Payload as stored: raw pixel rows for raw encodings, the file bytes for
        compressed ones.
    encoding : str
        A key of ``RAW_ENCODINGS`` for raw images, else the compressed format
        string (``"jpeg"``, ``"png"``, ``"16UC1; compressedDepth png"``, ...).
    width_px, height_px, step : int
        Raw images: size in pixels and bytes per row (rows may be padded); 0
        for compressed images, whose size is in the file.
    is_bigendian : bool
        Raw images: byte order of multi-byte pixels.
    source : str
        The recording's file name, for messages.
    fault : str, optional
        Why the message could not even be read (its payload is then empty);
        :meth:`decode` raises it.
    """

    stamp_ns: int  # capture stamp, ns
    camera_id: str  # cam0, cam1, ...
    topic: str  # topic or relative file name
    data: bytes | np.ndarray  # payload as stored
    encoding: str  # raw encoding or compressed format
    width_px: int = 0  # raw images: width, px
    height_px: int = 0  # raw images: height, px
    step: int = 0  # raw images: bytes per row, padding included
    is_bigendian: bool = False  # raw images: byte order
    source: str = ""  # recording file, for messages
    fault: str | None = None  # why the message itself was unreadable

    def _error(self, what: str) -> InputError:
        return InputError(
            f"{self.source}: topic '{self.topic}' at stamp {format_stamp(self.stamp_ns)}: {what}"
        )

    def decode(self) -> np.ndarray:
        """Decode the payload to pixels.

        Returns
        -------
        ndarray, shape (H, W) or (H, W, 3)
            Grey or BGR, ``uint8`` or ``uint16``, in native byte order.

        Raises
        ------
        InputError
            ``<source>: topic '<topic>' at stamp <s> s: <what>`` for an
            unsupported encoding, a payload too short for its size and step, or
            compressed data that does not decode.
        """
        if self.fault is not None:
            raise self._error(self.fault)
        if self.encoding in RAW_ENCODINGS:
            return self._decode_raw()
        return self._decode_compressed()

    def _decode_raw(self) -> np.ndarray:
        import cv2

        channels, kind, conversion = RAW_ENCODINGS[self.encoding]
        itemsize = int(kind[1])
        width, height = self.width_px, self.height_px
        row_bytes = width * channels * itemsize
        if width <= 0 or height <= 0:
            raise self._error(f"image size {width}x{height} px is empty")
        if self.step < row_bytes:
            raise self._error(
                f"step {self.step} bytes is less than a {self.encoding} row of {row_bytes} bytes"
            )
        buffer = np.frombuffer(memoryview(self.data).cast("B"), dtype=np.uint8)  # type: ignore[arg-type]  # numpy stubs: ndarray lacks __buffer__
        # the last row need not carry its padding
        needed = self.step * (height - 1) + row_bytes
        if buffer.size < needed:
            raise self._error(
                f"payload is {buffer.size} bytes, a {width}x{height} {self.encoding} image with step "
                f"{self.step} needs {needed}"
            )
        rows = np.lib.stride_tricks.as_strided(buffer, shape=(height, row_bytes), strides=(self.step, 1))
        order = ">" if self.is_bigendian else "<"
        pixels = np.ascontiguousarray(rows).view(f"{order}{kind}").reshape(height, width, channels)
        pixels = pixels.astype(f"={kind}", copy=False)
        if channels == 1:
            pixels = pixels[:, :, 0]
        if conversion is None:
            return np.ascontiguousarray(pixels)
        return cv2.cvtColor(np.ascontiguousarray(pixels), getattr(cv2, conversion))

    def _decode_compressed(self) -> np.ndarray:
        import cv2

        fmt = self.encoding.lower()
        payload = bytes(memoryview(self.data).cast("B"))  # type: ignore[arg-type]  # numpy stubs: ndarray lacks __buffer__
        if "compresseddepth" in fmt:
            payload = payload[COMPRESSED_DEPTH_HEADER:]
            if not payload.startswith(_PNG_MAGIC):
                raise self._error("compressedDepth payload holds no PNG after its 12-byte header")
        elif not any(name in fmt for name in COMPRESSED_FORMATS):
            supported = ", ".join([*RAW_ENCODINGS, *COMPRESSED_FORMATS, "compressedDepth"])
            raise self._error(f"unsupported image encoding {self.encoding!r} (supported: {supported})")
        if payload.startswith(_JPEG_SOI) and not payload.rstrip(b"\0").endswith(_JPEG_EOI):
            # libjpeg decodes a cut-off JPEG with a grey lower part and only a warning on
            # stderr; the board would then be detected in a half image, so refuse it here.
            raise self._error("JPEG data ends without its end-of-image marker (truncated or corrupt)")
        image = cv2.imdecode(np.frombuffer(payload, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        if image is None or image.size == 0:
            raise self._error(f"{self.encoding} data does not decode ({len(payload)} bytes, corrupt?)")
        if image.ndim == 3 and image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        if image.dtype not in (np.uint8, np.uint16):
            raise self._error(f"decoded to {image.dtype} pixels; expected 8 or 16 bit")
        return image
