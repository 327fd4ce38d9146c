; One ball from rooma to roomb: the shortest plan is pick, move, drop (3 steps).
(define (problem gripper-1ball)
  (:domain gripper-typed)
  (:objects rooma roomb - room ball1 - ball left right - gripper)
  (:init (at-robby rooma) (free left) (free right) (at ball1 rooma))
  (:goal (and (at ball1 roomb))))
