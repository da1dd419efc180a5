"""An XDMF 3 index of ``particles.h5``, so that ParaView opens the snapshots as a time series."""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py

from .atomic import write_text_atomic

__all__ = ["write_xdmf"]

_NUMBER = {"f": "Float", "i": "Int", "u": "UInt"}


def write_xdmf(h5_path: str | Path, xdmf_path: str | Path) -> None:
    """Write ``xdmf_path`` describing every snapshot in ``h5_path`` (a polyvertex grid per time)."""
    h5_path = Path(h5_path)
    lines = [
        '<?xml version="1.0" ?>',
        '<Xdmf Version="3.0">',
        "  <Domain>",
        '    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">',
    ]
    with h5py.File(h5_path, "r") as f:
        for key in sorted(f.get("snapshots", {})):
            group = f["snapshots"][key]
            n = group["position"].shape[0]
            lines.append(f'      <Grid Name="step{key}" GridType="Uniform">')
            lines.append(f'        <Time Value="{float(group.attrs["time"]):.9g}"/>')
            lines.append(f'        <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>')
            lines.append('        <Geometry GeometryType="XYZ">')
            lines.append(_item(h5_path.name, f"/snapshots/{key}/position", group["position"]))
            lines.append("        </Geometry>")
            for field in group:
                if field == "position":
                    continue
                data = group[field]
                kind = "Vector" if data.ndim == 2 else "Scalar"
                lines.append(f'        <Attribute Name={quoteattr(field)} AttributeType="{kind}" Center="Node">')
                lines.append(_item(h5_path.name, f"/snapshots/{key}/{field}", data))
                lines.append("        </Attribute>")
            lines.append("      </Grid>")
    lines += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    write_text_atomic(xdmf_path, "\n".join(lines))


def _item(file_name: str, dataset: str, data) -> str:
    dims = " ".join(str(d) for d in data.shape)
    number = _NUMBER[data.dtype.kind]
    return (
        f'          <DataItem Dimensions="{dims}" NumberType="{number}" Precision="{data.dtype.itemsize}" '
        f'Format="HDF">{file_name}:{dataset}</DataItem>'
    )
