schema: €ş handeye
