# frames per second of the keypoint files beside this one (breathless fit-pose reads it)
fps: 25.0
