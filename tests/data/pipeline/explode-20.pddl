; 20 objects: 20^6 = 64,000,000 ground instances of `mark`; one of them reaches the goal.
(define (problem explode-20)
  (:domain explode)
  (:objects o1 o2 o3 o4 o5 o6 o7 o8 o9 o10 o11 o12 o13 o14 o15 o16 o17 o18 o19 o20)
  (:init (item o1) (item o2) (item o3) (item o4) (item o5) (item o6) (item o7) (item o8) (item o9) (item o10) (item o11) (item o12) (item o13) (item o14) (item o15) (item o16) (item o17) (item o18) (item o19) (item o20))
  (:goal (marked o1 o2 o3 o4 o5 o6)))
