"""A reference segmentation server for ``RemoteDetector`` (wire format v1), wrapping YOLO-World.

Documentation, not part of the package or its tests: run it on a machine that has a GPU and
the model (``pip install ultralytics``; the weights download on first use)::

    python docs/examples/detector_server.py --model yolov8s-worldv2.pt --port 8500

and point cognav at it (``RemoteDetectorConfig(url="http://HOST:8500/detect")``). YOLO-World
gives boxes; with a ``*-seg`` model (or SAM behind it) send masks instead (see ``rle``).
The wire format is specified in ``docs/perception.md`` ("Remote detectors"). Only the
standard library, numpy, OpenCV and ultralytics are used; one request at a time.
"""

from __future__ import annotations

import argparse
import base64
import json
from http.server import BaseHTTPRequestHandler, HTTPServer
from typing import Any

import cv2
import numpy as np
from ultralytics import YOLOWorld

MAX_BODY = 64 * 1024 * 1024


def rle(mask: np.ndarray) -> dict[str, Any]:
    """COCO RLE with list counts: column-major runs, starting with a run of zeros."""
    flat = mask.astype(bool).ravel(order="F").astype(np.int8)
    edges = np.concatenate(([0], np.flatnonzero(np.diff(flat)) + 1, [flat.size]))
    counts = np.diff(edges).tolist()
    if flat.size and flat[0]:
        counts = [0, *counts]
    return {"size": [int(mask.shape[0]), int(mask.shape[1])], "counts": counts}


class Handler(BaseHTTPRequestHandler):
    model: YOLOWorld
    classes: tuple[str, ...] = ()
    conf: float = 0.1

    def do_POST(self) -> None:  # noqa: N802
        length = int(self.headers.get("Content-Length") or 0)
        if not 0 < length <= MAX_BODY:
            return self.reply(413, {"error": "body missing or too large"})
        try:
            req = json.loads(self.rfile.read(length))
            data = np.frombuffer(base64.b64decode(req["image"]), dtype=np.uint8)
            bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)  # ultralytics takes BGR arrays
            classes = tuple(str(c) for c in req["classes"])
            if bgr is None or bgr.shape[:2] != (req["height"], req["width"]) or not classes:
                raise ValueError("bad image or classes")
        except (KeyError, TypeError, ValueError) as exc:
            return self.reply(400, {"error": f"bad request: {exc}"})
        if classes != Handler.classes:  # re-encoding the text prompts is slow: only on change
            self.model.set_classes(list(classes))
            Handler.classes = classes
        result = self.model.predict(bgr, conf=self.conf, verbose=False)[0]
        h, w = bgr.shape[:2]
        boxes = result.boxes
        # a segmentation model's masks as polygons in frame pixels (no letterbox padding)
        polygons = result.masks.xy if result.masks is not None else None
        detections = []
        for i in range(len(boxes)):
            item: dict[str, Any] = {
                "label": classes[int(boxes.cls[i])],
                "score": float(boxes.conf[i]),
            }
            if polygons is not None:
                mask = np.zeros((h, w), dtype=np.uint8)
                if len(polygons[i]):
                    cv2.fillPoly(mask, [np.round(polygons[i]).astype(np.int32)], 1)
                item["mask"] = rle(mask)
            else:
                item["box"] = [float(v) for v in boxes.xyxy[i].tolist()]
            detections.append(item)
        return self.reply(200, {"detections": detections})

    def reply(self, status: int, body: dict[str, Any]) -> None:
        data = json.dumps(body).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default="yolov8s-worldv2.pt")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8500)
    p.add_argument("--conf", type=float, default=0.1, help="lowest score sent back")
    args = p.parse_args()
    Handler.model = YOLOWorld(args.model)
    Handler.conf = args.conf
    print(f"serving {args.model} on http://{args.host}:{args.port}/detect")
    HTTPServer((args.host, args.port), Handler).serve_forever()


if __name__ == "__main__":
    main()
