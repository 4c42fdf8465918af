"""The virtual camera: pinhole model and pose (:mod:`.camera`), OpenGL matrices
for PyBullet (:mod:`.gl`), rendering (:mod:`.render`) and OpenCV detection
(:mod:`.detect`). Public units are mm and centred pixels (x right, y up)."""
