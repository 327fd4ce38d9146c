; Unsolvable: every action keeps a ball either in a room or in a gripper, never both, yet
; the goal asks for ball1 to lie in roomb while the left gripper carries it.
(define (problem gripper-unsolvable)
  (:domain gripper-typed)
  (:objects rooma roomb - room ball1 - ball left right - gripper)
  (:init (at-robby rooma) (free left) (free right) (at ball1 rooma))
  (:goal (and (at ball1 roomb) (carry ball1 left))))
