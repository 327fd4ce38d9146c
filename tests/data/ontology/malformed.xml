<?xml version="1.0" encoding="UTF-8"?>
<!-- A kitting file whose SerialNumber element is closed by the wrong tag (line 14). -->
<KittingWorkstation
  xmlns="urn:kitting"
  xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <Name>ws</Name>
  <PrimaryLocation xsi:type="RelativeLocationInType">
    <Name>ws_location</Name>
    <RefObject>ws</RefObject>
    <Description>ws is in ws</Description>
  </PrimaryLocation>
  <Object xsi:type="PartType">
    <Name>part_a_1</Name>
    <SerialNumber>a1</Serial>
  </Object>
</KittingWorkstation>
