<?xml version="1.0" encoding="UTF-8"?>
<!--
  The exploration lifecycle of one robot (source document, section 3.4.1), one BehaviorTree per
  lifecycle state. Read "Explore" first: wait for the start order, negotiate the map origin,
  correct the frame, walk straight once, then loop: survey the surroundings; walk toward an
  adjacent undetermined area if there is one, else spiral-search a farther cell, route to it and
  follow the route; finish when no route reaches anything still to explore.
  {key} attributes are blackboard ports carrying data between leaves; other values are constants.
-->
<root BTCPP_format="4" main_tree_to_execute="Explore">

  <BehaviorTree ID="Explore">
    <Sequence name="Explore">
      <FailureIsRunning name="Initial">
        <HasStartOrder name="HasStartOrder"/>
      </FailureIsRunning>
      <SubTree ID="Negotiate" name="Negotiate" winner="{winner}"/>
      <SubTree ID="CorrectFrame" name="CorrectFrame" winner="{winner}"/>
      <!-- While exploring, a policy may mark what every sonar reading taken on the move proves
           (MarkWhileMoving asks it; the source's policies learn only when they stop to look). -->
      <Parallel name="ExploreWhileMapping" policy="success_on_one">
        <MarkWhileMoving name="MarkWhileMoving"/>
        <Sequence name="Exploration">
          <FailureIsSuccess name="FirstWalk">
            <SubTree ID="MoveDiscover" name="MoveDiscover"/>
          </FailureIsSuccess>
          <Repeat name="ExploreLoop" num_success="-1">
            <FailureIsSuccess name="KeepExploring">
              <Sequence name="Cycle">
                <SubTree ID="Survey" name="Survey"/>
                <Fallback name="GoNext">
                  <Sequence name="Adjacent">
                    <SubTree ID="ChooseDirection" name="ChooseDirection"/>
                    <FailureIsSuccess name="WalkAttempted">
                      <SubTree ID="MoveDiscover" name="MoveDiscover"/>
                    </FailureIsSuccess>
                  </Sequence>
                  <Sequence name="FartherAway">
                    <SubTree ID="SpiralSearch" name="SpiralSearch" target="{target}" opened="{opened}"/>
                    <SubTree ID="Route" name="Route" target="{target}" opened="{opened}" moves="{moves}"
                             route_target="{route_target}"/>
                    <FailureIsSuccess name="RouteAttempted">
                      <SubTree ID="FollowRoute" name="FollowRoute" moves="{moves}" route_target="{route_target}"/>
                    </FailureIsSuccess>
                  </Sequence>
                  <SubTree ID="Finish" name="Finish"/>
                </Fallback>
              </Sequence>
            </FailureIsSuccess>
          </Repeat>
        </Sequence>
      </Parallel>
    </Sequence>
  </BehaviorTree>

  <!-- INIT_NEGO; the closest to its own odometry origin wins; ties: STEP2 draws until one is
       left; READY from everyone. -->
  <BehaviorTree ID="Negotiate">
    <Sequence name="Negotiate">
      <SendInitNego name="SendInitNego"/>
      <AwaitInitNegos name="AwaitInitNegos"/>
      <Fallback name="DecideWinner">
        <IsWinnerDecided name="IsClosestToOrigin" winner="{winner}"/>
        <Retry name="UntilTieBroken" num_failures="1000">
          <Sequence name="TieBreak">
            <SendStep2 name="SendStep2" round="{round}"/>
            <AwaitStep2 name="AwaitStep2" round="{round}"/>
            <IsWinnerDecided name="IsHighestDraw" winner="{winner}"/>
          </Sequence>
        </Retry>
      </Fallback>
      <SendReady name="SendReady" winner="{winner}"/>
      <AwaitReady name="AwaitReady"/>
    </Sequence>
  </BehaviorTree>

  <!-- The winner's start pose is the map origin; a loser places itself relative to it. -->
  <BehaviorTree ID="CorrectFrame">
    <Sequence name="CorrectFrame">
      <Fallback name="WinnerOrLoser">
        <Sequence name="AsWinner">
          <IsWinner name="IsWinner" winner="{winner}"/>
          <TakeMapOrigin name="TakeMapOrigin"/>
        </Sequence>
        <PlaceRelativeToWinner name="AsLoser" winner="{winner}"/>
      </Fallback>
      <MarkStandingFree name="MarkStartFree"/>
    </Sequence>
  </BehaviorTree>

  <!-- Walk the preset distance or until the sonar sees an obstacle; mark the walk free;
       interrupted: handle the obstacle. -->
  <BehaviorTree ID="MoveDiscover">
    <Sequence name="MoveDiscover">
      <WalkDiscover name="WalkDiscover" walked_from="{walked_from}" walked_to="{walked_to}"
                    blocked="{blocked}" d_left="{d_left}" d_right="{d_right}"/>
      <MarkWalkedFree name="MarkWalkedFree" walked_from="{walked_from}" walked_to="{walked_to}"/>
      <Fallback name="FullDistanceOrObstacle">
        <Inverter name="WalkedFullDistance">
          <IsPathBlocked name="IsPathBlocked" blocked="{blocked}"/>
        </Inverter>
        <SubTree ID="Obstacle" name="Obstacle" walked_from="{walked_from}" walked_to="{walked_to}"
                 d_left="{d_left}" d_right="{d_right}"/>
      </Fallback>
    </Sequence>
  </BehaviorTree>

  <!-- An obstacle about the robot's size at the sonar distance, the gap before it free. -->
  <BehaviorTree ID="Obstacle">
    <Sequence name="Obstacle">
      <MarkObstacle name="MarkObstacle" walked_from="{walked_from}" walked_to="{walked_to}"
                    d_left="{d_left}" d_right="{d_right}"/>
    </Sequence>
  </BehaviorTree>

  <!-- Look at the neighbours, marking each XH or XO: the seed policy looks at all four (ahead,
       one side, the other side, behind: 360 degrees of turning in 90-degree steps, turning the
       way that keeps the sum of all turns near zero, so a turn-scale error of the odometry
       cannot build up); a policy may look only where something is left to learn, or skip. -->
  <BehaviorTree ID="Survey">
    <Fallback name="Survey">
      <IsSurroundingKnown name="IsSurroundingKnown"/>
      <Sequence name="LookAround">
        <PlanSurvey name="PlanSurvey" looks="{looks}"/>
        <FailureIsSuccess name="UntilLooksDone">
          <Repeat name="EachLook" num_success="-1">
            <Sequence name="Look">
              <NextLook name="NextLook" looks="{looks}" turn="{turn}" remaining="{looks}"/>
              <TurnBy name="FaceNeighbour" angle="{turn}"/>
              <ReadSonar name="ReadSonar" d_left="{d_left}" d_right="{d_right}"/>
              <MarkSurvey name="MarkNeighbour" d_left="{d_left}" d_right="{d_right}"/>
            </Sequence>
          </Repeat>
        </FailureIsSuccess>
      </Sequence>
    </Fallback>
  </BehaviorTree>

  <!-- Toward a suspected obstacle first, else the suspected-free area with the smallest turn. -->
  <BehaviorTree ID="ChooseDirection">
    <Sequence name="ChooseDirection">
      <ChooseDirection name="PickAdjacentArea" turn="{turn}"/>
      <TurnBy name="FaceArea" angle="{turn}"/>
    </Sequence>
  </BehaviorTree>

  <!-- Everything around is known: the nearest cell still to explore (spiral order for the
       seed policy), announced to the team when the policy coordinates. -->
  <BehaviorTree ID="SpiralSearch">
    <Sequence name="SpiralSearch">
      <PickTarget name="PickTarget" target="{target}" utility="{utility}" opened="{opened}"/>
      <ClaimTarget name="ClaimTarget" target="{target}" utility="{utility}"/>
    </Sequence>
  </BehaviorTree>

  <!-- A path on the 30 cm map, cut at the first unknown cell it crosses. -->
  <BehaviorTree ID="Route">
    <Sequence name="Route">
      <PlanRoute name="PlanRoute" target="{target}" opened="{opened}" moves="{moves}" route_target="{route_target}"/>
    </Sequence>
  </BehaviorTree>

  <!-- One turn and one straight walk per segment; an obstacle ends the route early. Then line
       up with the map's cells (so the survey's neighbours are whole cells). -->
  <BehaviorTree ID="FollowRoute">
    <Sequence name="FollowRoute">
      <BeginRoute name="BeginRoute" blocked="{blocked}"/>
      <FailureIsSuccess name="UntilRouteEnds">
        <Repeat name="EachSegment" num_success="-1">
          <Sequence name="Segment">
            <NextMove name="NextMove" moves="{moves}" turn="{turn}" distance="{distance}" remaining="{moves}"/>
            <TurnBy name="FaceSegment" angle="{turn}"/>
            <WalkDiscover name="WalkSegment" distance="{distance}" walked_from="{walked_from}"
                          walked_to="{walked_to}" blocked="{blocked}" d_left="{d_left}" d_right="{d_right}"/>
            <MarkWalkedFree name="MarkSegmentFree" walked_from="{walked_from}" walked_to="{walked_to}"/>
            <Inverter name="StopIfBlocked">
              <IsPathBlocked name="IsSegmentBlocked" blocked="{blocked}"/>
            </Inverter>
          </Sequence>
        </Repeat>
      </FailureIsSuccess>
      <Fallback name="BlockedOrArrived">
        <Sequence name="Blocked">
          <IsPathBlocked name="WasRouteBlocked" blocked="{blocked}"/>
          <SubTree ID="Obstacle" name="Obstacle" walked_from="{walked_from}" walked_to="{walked_to}"
                   d_left="{d_left}" d_right="{d_right}"/>
        </Sequence>
        <Sequence name="Arrived">
          <FaceGridAxis name="FaceGridAxis" turn="{turn}"/>
          <TurnBy name="AlignWithCells" angle="{turn}"/>
          <MarkStandingFree name="MarkArrivalFree"/>
        </Sequence>
      </Fallback>
      <NoteTargetReached name="NoteTargetReached" route_target="{route_target}" blocked="{blocked}"
                         walked_to="{walked_to}"/>
    </Sequence>
  </BehaviorTree>

  <!-- No route reaches anything unknown or undetermined: the room is explored. -->
  <BehaviorTree ID="Finish">
    <SuccessIsRunning name="Finish">
      <DeclareFinished name="DeclareFinished"/>
    </SuccessIsRunning>
  </BehaviorTree>

</root>
