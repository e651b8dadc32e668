"""The swept wheel mesh as :func:`sandsteer.geometry.wheels.swept_profile_mesh` built it before
its per-element work was vectorised (main at c68a4f1): one quad and one side-face triangle at a
time, in plain Python. Kept only to check the vectorised builder bit for bit in tests; the side
face's template (``_side_face``) is the library's own, which that change left alone."""

import numpy as np

from sandsteer.geometry.mesh import TriMesh
from sandsteer.geometry.wheels import _side_face


def swept_profile_mesh_loops(profile_psi, profile_rho, y_m, twist_rad, segment_m, name, side_factor=1.0):
    """Same arguments and mesh as ``swept_profile_mesh``, quad by quad and triangle by triangle."""
    profile_psi = np.asarray(profile_psi, dtype=float)
    profile_rho = np.asarray(profile_rho, dtype=float)
    y_m = np.asarray(y_m, dtype=float)
    twist_rad = np.asarray(twist_rad, dtype=float)
    k_count, s_count = len(profile_psi), len(y_m)
    angle = profile_psi[None, :] + twist_rad[:, None]
    tread = np.stack(
        [profile_rho * np.cos(angle), np.broadcast_to(y_m[:, None], angle.shape), profile_rho * np.sin(angle)],
        axis=-1,
    ).reshape(-1, 3)
    vid = np.arange(s_count * k_count).reshape(s_count, k_count)
    faces = []
    for s in range(s_count - 1):
        for k in range(k_count):
            a, b = vid[s, k], vid[s, (k + 1) % k_count]
            c, d = vid[s + 1, (k + 1) % k_count], vid[s + 1, k]
            ac = np.sum((tread[a] - tread[c]) ** 2)
            bd = np.sum((tread[b] - tread[d]) ** 2)
            upper = 0.5 * (y_m[s] + y_m[s + 1]) >= 0.0
            if ac < bd * (1.0 - 1e-9) or (upper and ac <= bd * (1.0 + 1e-9)):
                faces += [(a, c, b), (a, d, c)]
            else:
                faces += [(a, d, b), (b, d, c)]
    vertices = [tread]
    next_id = len(tread)
    face_psi, face_rho, face_tris = _side_face(profile_psi, profile_rho, list(range(k_count)), k_count, segment_m,
                                               side_factor)
    for s, outward in ((0, -1.0), (s_count - 1, 1.0)):
        interior = np.arange(len(face_psi)) + next_id

        def ident(i, s=s, interior=interior):
            return int(vid[s, i]) if i < k_count else int(interior[i - k_count])

        psi = face_psi + twist_rad[s]
        pts = np.stack([face_rho * np.cos(psi), np.full(len(psi), y_m[s]), face_rho * np.sin(psi)], axis=1)
        vertices.append(pts)
        next_id += len(pts)
        all_pts = np.concatenate(vertices)
        for tri in face_tris:
            ids = [ident(i) for i in tri]
            p = all_pts[ids]
            normal_y = np.cross(p[1] - p[0], p[2] - p[0])[1]
            faces.append(tuple(ids) if normal_y * outward > 0 else (ids[0], ids[2], ids[1]))
    return TriMesh(np.concatenate(vertices), np.array(faces), name)
