; Gripper with a syntax error: the precondition of `pick` (line 13) is never closed, so the
; file ends with the (define of line 3 still open.
(define (domain gripper-typed)
  (:requirements :strips :typing)
  (:types room ball gripper)
  (:predicates (at-robby ?r - room)
               (at ?b - ball ?r - room)
               (free ?g - gripper)
               (carry ?o - ball ?g - gripper))
  (:action pick
    :parameters (?obj - ball ?room - room ?gripper - gripper)
    :precondition
      (and (at ?obj ?room) (at-robby ?room) (free ?gripper)
    :effect (and (carry ?obj ?gripper) (not (at ?obj ?room)) (not (free ?gripper)))))
