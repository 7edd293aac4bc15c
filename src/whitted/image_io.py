"""Reading and writing images: PNG (sRGB, 8-bit), EXR and NPY (linear float32).

The one home for the rendering contract's "Units and outputs": a render is a
linear float image (height, width, 3), row 0 at the top.  ``.exr`` and
``.npy`` keep the linear values as float32; ``.png`` is for looking: clamped
to [0, 1], sRGB-encoded, rounded to 8 bits.  Reading a PNG decodes sRGB back
to linear, so every image the project compares is linear.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from whitted.errors import InputError

FORMATS = (".png", ".exr", ".npy")


def _colour():
    """colour-science, imported when first needed (it takes most of a second)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # it warns that matplotlib is absent
        import colour
    return colour


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] to sRGB-encoded [0, 1] (IEC 61966-2-1), via colour-science."""
    return np.asarray(_colour().models.eotf_inverse_sRGB(np.clip(linear, 0.0, 1.0)))


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """sRGB-encoded [0, 1] to linear, via colour-science."""
    return np.asarray(_colour().models.eotf_sRGB(encoded))


def to_png_bytes(image: np.ndarray) -> np.ndarray:
    """The 8-bit sRGB pixels a PNG of this linear image holds."""
    return np.round(srgb_encode(image) * 255.0).astype(np.uint8)


def check_format(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise InputError(f"unsupported image format {ext!r}; use one of {', '.join(FORMATS)}", str(path))
    return ext


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Write a linear float image (H, W, 3) in the format the extension names."""
    path = Path(path)
    ext = check_format(path)
    image = np.asarray(image, dtype=np.float64)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"an image is (height, width, 3), got {image.shape}")
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    if ext == ".npy":
        np.save(path, image.astype(np.float32))
    elif ext == ".exr":
        import OpenEXR

        rgb = np.ascontiguousarray(image.astype(np.float32))
        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        with OpenEXR.File(header, {"RGB": rgb}) as f:
            f.write(str(path))
    else:
        from PIL import Image

        Image.fromarray(to_png_bytes(image), mode="RGB").save(path)


def read_image(path: str | Path) -> np.ndarray:
    """Read an image as linear float64 (H, W, 3); a clear InputError for anything wrong."""
    path = Path(path)
    ext = check_format(path)
    if not path.is_file():
        raise InputError("no such image file", str(path))
    try:
        if ext == ".npy":
            image = np.load(path, allow_pickle=False)
        elif ext == ".exr":
            import OpenEXR

            with OpenEXR.File(str(path)) as f:
                channels = f.channels()
                if "RGB" in channels:
                    image = channels["RGB"].pixels
                elif "RGBA" in channels:
                    image = channels["RGBA"].pixels[..., :3]
                elif "Y" in channels:
                    image = channels["Y"].pixels
                else:
                    raise InputError(f"EXR has no RGB channels (it has {', '.join(channels)})", str(path))
        else:
            from PIL import Image

            with Image.open(path) as im:
                if im.mode not in ("RGB", "RGBA", "L"):
                    im = im.convert("RGB")
                raw = np.asarray(im, dtype=np.float64) / 255.0
            image = srgb_decode(raw)
    except InputError:
        raise
    except Exception as exc:  # a broken file: say so, without a traceback
        raise InputError(f"cannot read image: {exc}", str(path)) from exc
    image = np.asarray(image, dtype=np.float64)
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"not an RGB image: shape {image.shape}", str(path))
    return image[..., :3]
