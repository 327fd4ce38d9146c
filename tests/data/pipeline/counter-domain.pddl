; A numeric domain (PDDL 2.1 numeric fluents): raise a counter to a target value.
(define (domain counter)
  (:requirements :strips :numeric-fluents)
  (:functions (value) (target))
  (:action increment
    :parameters ()
    :precondition (< (value) (target))
    :effect (increase (value) 1)))
