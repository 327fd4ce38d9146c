; A kitting domain written the way NIST's 2013-2014 files are: it declares requirements
; (derived predicates, action costs) it never uses, and mixes upper and lower case.
(define (domain Tidy-Not)
	(:requirements :strips :typing :derived-predicates :action-costs)
	(:types Robot KitTray WorkTable)
	(:predicates
		(robot-empty ?r - Robot)
		(robot-holds-kittray ?r - Robot ?t - KitTray)
		(kittray-on ?t - KitTray ?w - WorkTable)
		(worktable-empty ?w - WorkTable))
	(:action put-kittray
		:parameters (?r - Robot ?t - KitTray ?w - WorkTable)
		:precondition (and (robot-holds-kittray ?r ?t) (worktable-empty ?w))
		:effect (and (not (robot-holds-kittray ?r ?t)) (not (worktable-empty ?w))
		             (robot-empty ?r) (kittray-on ?t ?w)))
)
