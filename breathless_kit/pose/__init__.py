"""Pose fitting: from a dancer's keypoints or video to a robot motif."""
