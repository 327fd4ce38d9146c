; Count from 0 to 3: exactly three increments.
(define (problem counter-3)
  (:domain counter)
  (:init (= (value) 0) (= (target) 3))
  (:goal (>= (value) 3)))
