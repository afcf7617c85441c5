#!/usr/bin/env bash
# Session 38, call 5: the vase's hue casts at 24 x 512^2 unclipped (jobs_g38b; the clipped ones
# ran in call 4, w36e.tgz).
NOWARM=1 DEADLINE=150 bash .gpu/s31.sh g38b .gpu/jobs_g38b.txt 8
