# Every frame as the camera renders it.
name: none
