"""The staging folder of one upload: a byte budget, safe file names, safe zip extraction.

Zip archives are checked before extraction: member names must be relative, without ``..``,
absolute paths or links; the declared uncompressed total must stay under the limit (zip bombs),
and extraction counts real bytes against the same limit.
"""

from __future__ import annotations

import shutil
import stat
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from core.errors import InvalidData

CHUNK = 1 << 20
"""Bytes read at a time when copying or counting a file."""

class UploadTooLarge(InvalidData):
    """The upload is over the configured size limit (HTTP 413)."""


@dataclass(frozen=True)
class StagedFile:
    """One received file: its client-side name and where it lies in the staging folder."""

    name: str
    path: Path


class Staging:
    """A private folder for one upload, removed when the upload ends, however it ends.

    Args:
        root: parent of the staging folders (inside the data folder, same filesystem as the
            final place, so the last step is a rename).
        max_bytes: the byte budget of the whole upload.
    """

    def __init__(self, root: Path, max_bytes: int) -> None:
        self.root = Path(root)
        self.max_bytes = max_bytes
        self.used = 0
        self.root.mkdir(parents=True, exist_ok=True)
        self.dir = self.root / f".upload-{uuid.uuid4().hex}"
        self.dir.mkdir()

    def __enter__(self) -> Staging:
        return self

    def __exit__(self, *exc: object) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    def charge(self, n: int) -> None:
        """Count ``n`` more bytes against the budget.

        Raises:
            UploadTooLarge: the budget is exceeded.
        """
        self.used += n
        if self.used > self.max_bytes:
            raise UploadTooLarge(f"the upload exceeds the limit of {self.max_bytes} bytes")

    def new_path(self, name: str) -> Path:
        """A fresh path in the staging folder for a client file called ``name``."""
        safe = _safe_name(name)
        folder = self.dir / f"in-{uuid.uuid4().hex[:8]}"
        folder.mkdir()
        return folder / safe

    def unzip(self, archive: Path) -> list[StagedFile]:
        """Extract a zip safely; return its files (the folder level, if one, is dropped).

        Raises:
            InvalidData: a bad archive, an unsafe member name, a link, or nested folders.
            UploadTooLarge: the declared or the real uncompressed size is over the budget.
        """
        try:
            zf = zipfile.ZipFile(archive)
        except (zipfile.BadZipFile, OSError) as exc:
            raise InvalidData(f"{archive.name}: not a readable zip archive ({exc})") from exc
        with zf:
            members = [m for m in zf.infolist() if not m.is_dir()]
            declared = sum(m.file_size for m in members)
            if self.used + declared > self.max_bytes:
                raise UploadTooLarge(
                    f"{archive.name} unpacks to {declared} bytes; the limit is {self.max_bytes}")
            names = [_check_member(m) for m in members]
            prefix = _common_folder(names)
            out_dir = self.dir / f"zip-{uuid.uuid4().hex[:8]}"
            out_dir.mkdir()
            staged = []
            for member, name in zip(members, names, strict=True):
                rel = PurePosixPath(name).relative_to(prefix) if prefix else PurePosixPath(name)
                if len(rel.parts) != 1:
                    raise InvalidData(f"{archive.name}: {name!r} is in a nested folder; "
                                      "a recording is one flat folder")
                target = out_dir / _safe_name(rel.name)
                self._extract(zf, member, target)
                staged.append(StagedFile(rel.name, target))
            return staged

    def _extract(self, zf: zipfile.ZipFile, member: zipfile.ZipInfo, target: Path) -> None:
        try:
            with zf.open(member) as src, open(target, "wb") as dst:
                while chunk := src.read(CHUNK):
                    self.charge(len(chunk))
                    dst.write(chunk)
        except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
            raise InvalidData(f"{member.filename!r} cannot be extracted ({exc})") from exc


def _safe_name(name: str) -> str:
    base = PurePosixPath(name.replace("\\", "/")).name
    if not base or base in (".", "..") or base.startswith(".") or "\x00" in base:
        raise InvalidData(f"file name {name[:_MAX_NAME]!r} is not allowed")
    if len(base.encode("utf-8", "surrogatepass")) > _MAX_NAME:
        raise InvalidData(f"file name {base[:40]!r}... is {len(base)} characters long; at most "
                          f"{_MAX_NAME} bytes are allowed")
    return base


_MAX_NAME = 200  # bytes of a file name (file systems allow 255)


def _check_member(member: zipfile.ZipInfo) -> str:
    name = member.filename
    path = PurePosixPath(name.replace("\\", "/"))
    mode = member.external_attr >> 16
    if path.is_absolute() or ".." in path.parts or name.startswith("/") or ":" in path.parts[0]:
        raise InvalidData(f"zip member {name!r} escapes its folder")
    if stat.S_ISLNK(mode):
        raise InvalidData(f"zip member {name!r} is a symbolic link; links are not allowed")
    return str(path)


def _common_folder(names: list[str]) -> PurePosixPath | None:
    parents = {PurePosixPath(n).parts[0] for n in names if len(PurePosixPath(n).parts) > 1}
    if len(parents) == 1 and all(len(PurePosixPath(n).parts) > 1 for n in names):
        return PurePosixPath(parents.pop())
    return None

