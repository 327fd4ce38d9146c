; A domain whose grounding explodes: `mark` has six parameters over every object, so a
; problem with n objects has n^6 reachable ground actions (64 million for 20 objects).
; Planners that ground first (Fast Downward) run out of memory before they search.
(define (domain explode)
  (:requirements :strips)
  (:predicates (item ?x) (marked ?a ?b ?c ?d ?e ?f))
  (:action mark
    :parameters (?a ?b ?c ?d ?e ?f)
    :precondition (and (item ?a) (item ?b) (item ?c) (item ?d) (item ?e) (item ?f))
    :effect (marked ?a ?b ?c ?d ?e ?f)))
