; Generated from aas_plan's libero schema — do not edit; regenerate with
; `aas-plan domain -o domains/libero.pddl` (a test fails when it drifts from the schema).
(define (domain libero)
  (:requirements :strips :typing)
  (:types
    thing - object
    movable fixture region - thing
  )
  (:predicates
    (on ?x - thing ?y - thing)
    (in ?x - thing ?r - thing)
    (at ?x - movable ?l - thing)
    (grasped ?x - movable)
    (hand_empty)
    (clear ?x - thing)
    (accessible ?l - thing)
    (opened ?u - thing)
    (closed ?u - thing)
    (turned_on ?u - thing)
    (turned_off ?u - thing)
    (support ?l - thing)
    (container ?r - region)
    (openable ?u - thing)
    (door_of ?u - thing ?c - thing)
    (switchable ?u - thing)
    (slides ?o - movable)
    (zone ?r - region)
  )
  (:action pick
    :parameters (?o - movable ?l - thing)
    :precondition (and
      (hand_empty)
      (at ?o ?l)
      (clear ?o)
      (accessible ?l)
    )
    :effect (and
      (grasped ?o)
      (clear ?l)
      (not (hand_empty))
      (not (at ?o ?l))
      (not (on ?o ?l))
      (not (in ?o ?l))
    )
  )
  (:action place_on
    :parameters (?o - movable ?t - thing)
    :precondition (and
      (grasped ?o)
      (support ?t)
      (accessible ?t)
    )
    :effect (and
      (on ?o ?t)
      (at ?o ?t)
      (hand_empty)
      (not (grasped ?o))
      (not (clear ?t))
    )
  )
  (:action place_in
    :parameters (?o - movable ?c - region)
    :precondition (and
      (grasped ?o)
      (container ?c)
      (accessible ?c)
    )
    :effect (and
      (in ?o ?c)
      (at ?o ?c)
      (hand_empty)
      (not (grasped ?o))
    )
  )
  (:action push
    :parameters (?o - movable ?f - region ?t - region)
    :precondition (and
      (hand_empty)
      (slides ?o)
      (at ?o ?f)
      (clear ?o)
      (zone ?f)
      (zone ?t)
    )
    :effect (and
      (on ?o ?t)
      (at ?o ?t)
      (clear ?f)
      (not (at ?o ?f))
      (not (on ?o ?f))
      (not (clear ?t))
    )
  )
  (:action open
    :parameters (?u - thing ?c - thing)
    :precondition (and
      (hand_empty)
      (openable ?u)
      (closed ?u)
      (door_of ?u ?c)
    )
    :effect (and
      (opened ?u)
      (accessible ?c)
      (not (closed ?u))
    )
  )
  (:action close
    :parameters (?u - thing ?c - thing)
    :precondition (and
      (hand_empty)
      (openable ?u)
      (opened ?u)
      (door_of ?u ?c)
    )
    :effect (and
      (closed ?u)
      (not (opened ?u))
      (not (accessible ?c))
    )
  )
  (:action turn_on
    :parameters (?u - thing)
    :precondition (and
      (hand_empty)
      (switchable ?u)
      (turned_off ?u)
    )
    :effect (and
      (turned_on ?u)
      (not (turned_off ?u))
    )
  )
  (:action turn_off
    :parameters (?u - thing)
    :precondition (and
      (hand_empty)
      (switchable ?u)
      (turned_on ?u)
    )
    :effect (and
      (turned_off ?u)
      (not (turned_on ?u))
    )
  )
)
