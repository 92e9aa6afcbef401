"""Headless pictures of a :class:`~mlmp_brian.body.NaoBody`: snapshots and videos.

The camera uses PyBullet's TinyRenderer (software, works in DIRECT mode, no
display) and follows the robot's torso.  Nothing renders unless a frame is
asked for: the body's physics loop never calls the camera, the caller does
(e.g. every 4th control tick for a 25 fps video of a 10 ms loop).
"""
import os
from pathlib import Path

import numpy as np
import pybullet as p

from mlmp_brian.errors import InputError
from mlmp_brian.provenance import atomic_path


class FollowCamera:
    """A camera that looks at the robot's torso from a fixed distance and angle.

    Parameters
    ----------
    body : NaoBody
        The body to film (its PyBullet client is used).
    width, height : int
        Image size (pixels).
    distance : float
        Distance from the torso (m).
    yaw_deg, pitch_deg : float
        Camera yaw about the vertical and pitch (deg, negative looks down).
    """

    def __init__(self, body, width=480, height=360, distance=1.1, yaw_deg=45.0, pitch_deg=-15.0):
        if int(width) < 16 or int(height) < 16:
            raise InputError("camera images need at least 16 x 16 pixels", key="camera")
        self.body = body
        self.width, self.height = int(width), int(height)
        self.distance, self.yaw_deg, self.pitch_deg = float(distance), float(yaw_deg), float(pitch_deg)
        self.frames = []

    def render(self):
        """Render one RGB frame now.

        Returns
        -------
        ndarray, shape (height, width, 3), uint8
        """
        kw = {"physicsClientId": self.body.client}
        target = p.getBasePositionAndOrientation(self.body.robot_id, **kw)[0]
        view = p.computeViewMatrixFromYawPitchRoll(target, self.distance, self.yaw_deg,
                                                   self.pitch_deg, 0.0, 2)
        proj = p.computeProjectionMatrixFOV(50.0, self.width / self.height, 0.05, 20.0)
        _, _, rgba, _, _ = p.getCameraImage(self.width, self.height, view, proj,
                                            renderer=p.ER_TINY_RENDERER, **kw)
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)
        return rgba[:, :, :3].copy()

    def capture(self):
        """Render one frame and keep it for :meth:`write_video`."""
        frame = self.render()
        self.frames.append(frame)
        return frame

    def snapshot(self, path):
        """Write the current view as a PNG file; return its path."""
        import imageio.v2 as imageio
        path = Path(path)
        with atomic_path(path) as tmp:
            imageio.imwrite(tmp, self.render(), format="png")
        return path

    def write_video(self, path, fps=25.0):
        """Write the captured frames as MP4 (``.mp4``, needs imageio-ffmpeg) or GIF (``.gif``).

        Parameters
        ----------
        path : str or Path
            Output file; its suffix chooses the format.
        fps : float
            Frames per second of the video (1/s).
        """
        import imageio.v2 as imageio
        path = Path(path)
        if not self.frames:
            raise InputError("no frames captured: call capture() while simulating", key="video")
        suffix = path.suffix.lower()
        if suffix not in (".mp4", ".gif"):
            raise InputError("video files must end in .mp4 or .gif", source=path)
        with atomic_path(path) as tmp:
            # the writers pick their format from the suffix: write beside, then move
            named = tmp.with_name(tmp.name + suffix)
            try:
                if suffix == ".mp4":
                    writer = imageio.get_writer(named, format="FFMPEG", mode="I", fps=fps,
                                                codec="libx264", macro_block_size=8)
                else:
                    writer = imageio.get_writer(named, format="GIF", mode="I",
                                                duration=1.0 / fps)
                with writer:
                    for frame in self.frames:
                        writer.append_data(frame)
                os.replace(named, tmp)
            finally:
                if named.exists():
                    named.unlink()
        return path
