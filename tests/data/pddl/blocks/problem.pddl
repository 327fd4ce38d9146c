; C is on A; A and B on the table. Goal: the tower A on B on C.
(define (problem blocks-3)
  (:domain blocks)
  (:objects a b c)
  (:init (clear c) (clear b) (on c a) (ontable a) (ontable b) (handempty))
  (:goal (and (on a b) (on b c))))
